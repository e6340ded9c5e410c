"""The road grade of a logged drive: dz/ds from its speed and its (noisy, quantised) elevation, over the
distance driven (:func:`road_grade`; :mod:`vega_core.pino.logs` gives it to every log with an elevation
column, its module docstring says why over distance and not time)."""

from __future__ import annotations

import numpy as np

#: distance step of the elevation profile in :func:`road_grade`, m
GRADE_STEP_M = 5.0
#: an elevation change larger than this within one ``GRADE_STEP_M`` step (a 50 % slope: no public road) is a
#: sensor jump (GPS altitude re-acquired after a garage or tunnel, barometric re-calibration), not road, m
ELEV_JUMP_M = 2.5


def road_grade(v_ms: np.ndarray, elev_m: np.ndarray, dt_s: float, smooth_m: float = 200.0,
               max_grade: float = 0.15, info: dict | None = None) -> np.ndarray:
    """Road inclination dz/ds (-) from speed and (quantised) elevation, smoothed over ``smooth_m`` of distance.

    Parameters
    ----------
    v_ms : (T,) speed on a uniform time grid, m/s
    elev_m : (T,) elevation, m (GPS / map / barometric; noisy and quantised)
    dt_s : grid step, s
    smooth_m : moving-average length over distance, m
    max_grade : the result is clipped to +-this
    info : if given, filled with ``elev_jumps`` (count of jumps; one may span two 5-m steps), ``elev_jumps_m``
        (sum of |jump|, m) and
        ``elev_jumps_net_m`` (their signed sum, m) of the jumps taken out

    Returns
    -------
    (T,) dz/ds with s the distance driven (cumulative v dt, along the road), so it is sin(alpha). Elevation
    is re-sampled over distance every ``GRADE_STEP_M`` = 5 m (samples at the same distance, i.e. while
    stopped, are averaged: v ~ 0 adds no distance and cannot make a slope); steps of more than
    ``ELEV_JUMP_M`` within one 5-m step are sensor jumps and are taken out (such a step takes the mean slope of the
    100 m of road either side of it);
    then a centred moving average of ``smooth_m``, a central difference, and the map back to time. Zero when
    the drive is shorter than ``2 * smooth_m``.
    """
    s = np.concatenate([[0.0], np.cumsum(v_ms[1:] * dt_s)])
    if s[-1] < 2 * smooth_m:
        return np.zeros_like(v_ms)
    ds = GRADE_STEP_M
    sg = np.arange(0.0, s[-1], ds)
    # elevation as a function of distance: average over samples at the same distance (stops)
    su, inv = np.unique(s, return_inverse=True)
    zu = np.bincount(inv, weights=elev_m) / np.bincount(inv)
    zg = np.interp(sg, su, zu)
    dz = np.diff(zg)
    jump = np.abs(dz) > ELEV_JUMP_M
    if info is not None:
        runs = int(np.count_nonzero(jump[1:] & ~jump[:-1]) + (jump[0] if jump.size else 0))
        info.update(elev_jumps=runs, elev_jumps_m=float(np.abs(dz[jump]).sum()),
                    elev_jumps_net_m=float(dz[jump].sum()))
    if jump.any():  # a jump step takes the mean slope of the road around it (100 m either side, jumps excluded)
        h = int(round(100.0 / ds))
        for i in np.flatnonzero(jump):
            near = slice(max(0, i - h), i + h + 1)
            ok = ~jump[near]
            dz[i] = float(dz[near][ok].mean()) if ok.any() else 0.0
        zg = zg[0] + np.concatenate([[0.0], np.cumsum(dz)])
    k = max(3, int(smooth_m / ds))
    kern = np.ones(k) / k
    zpad = np.concatenate([np.full(k, zg[0]), zg, np.full(k, zg[-1])])
    zs = np.convolve(zpad, kern, mode="same")[k:-k]
    gr = np.gradient(zs, ds)
    return np.clip(np.interp(s, sg, gr), -max_grade, max_grade)
