"""Real drive logs -> one :class:`DriveLog` (uniform time grid, SI units, validity mask).

Formats (detected from the header line)
---------------------------------------
``tesla``  comma-separated: ``Time`` s, ``Speed`` m/s, ``BatteryPower`` W (> 0 discharge), ``Acceleration`` m/s^2
           (the EV-PINO Tesla Model 3 log; extra columns such as ``*_SG`` are ignored).
``bmw``    ``;``-separated, latin-1 (TUM BMW i3 trips): ``Time [s]``, ``Velocity [km/h]``, ``Elevation [m]``,
           ``Longitudinal Acceleration [m/s^2]``, ``Battery Voltage [V]``, ``Battery Current [A]`` (negative =
           discharge, so ``P_bat = -V I``), ``SoC [%]``.
Files may be gzip-compressed (``.gz``).

Cleaning
--------
Rows whose time is NaN or not increasing are dropped; each channel is linearly interpolated onto a uniform grid
of ``rate_hz`` (default 10 Hz) across its own NaN holes. Grid samples that fall in a hole of a required channel
(speed, power) longer than ``max_gap_s`` are flagged ``valid = False`` and excluded from losses and fit metrics.
An all-NaN required column, a log shorter than a few samples, or a speed column that is clearly km/h while the
header says m/s raise :class:`ValueError` saying what is wrong.

HVAC
----
BMW logs also carry cabin heating and air-conditioning power (``p_hvac_w`` = Heating Power CAN + AirCon
Power). By default it stays in the battery power (the paper's constant P_aux absorbs it); ``hvac="subtract"``
removes it so that P_aux is the base load (least squares on winter trip B02: R^2 0.744 -> 0.938).

Acceleration
------------
``a_ms2`` is by default derived from speed (Savitzky-Golay first derivative over ``accel_window_s`` = 1.1 s).
The measured acceleration column is kept as ``a_meas_ms2``. On the Tesla log the measured column fits
battery power markedly worse (least squares, train 757 s / test 200 s: test MAE 1.89 kW, R^2 0.949 with the
measured column vs 0.96 kW, R^2 0.987 with the derived one), so derived is the default.
"""

from __future__ import annotations

import gzip
import io
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from vega_core.energy.physics import G_M_S2, KMH_PER_MS

#: a speed column declared m/s whose maximum exceeds this is almost surely km/h (75 m/s = 270 km/h)
MAX_PLAUSIBLE_SPEED_MS = 75.0


@dataclass
class DriveLog:
    """One drive on a uniform time grid, SI units.

    Attributes
    ----------
    t_s : np.ndarray, shape (T,)      time since the start of the log, s (uniform, step ``1/rate_hz``)
    v_ms : np.ndarray, shape (T,)     vehicle speed, m/s (>= 0)
    a_ms2 : np.ndarray, shape (T,)    longitudinal acceleration used by the physics, m/s^2 (derived from speed
                                      by default, plus ``g * grade`` when the road grade is known)
    p_bat_w : np.ndarray, shape (T,)  battery power, W (> 0 discharge)
    valid : np.ndarray, shape (T,)    bool; False inside gaps longer than ``max_gap_s``
    rate_hz : float                   sampling rate of the grid, Hz
    a_meas_ms2 : np.ndarray | None    the log's own acceleration column, m/s^2, if it has one
    elev_m : np.ndarray | None        elevation, m, if logged
    soc_pct : np.ndarray | None       state of charge, %, if logged
    p_hvac_w : np.ndarray | None      logged cabin heating + air-conditioning power, W (BMW i3 logs)
    grade : np.ndarray | None         road grade dz/ds (-), when derived from elevation
    source : str                      format: ``tesla``, ``bmw`` or ``synthetic``
    name : str                        label (file stem)
    """

    t_s: np.ndarray
    v_ms: np.ndarray
    a_ms2: np.ndarray
    p_bat_w: np.ndarray
    valid: np.ndarray
    rate_hz: float
    a_meas_ms2: np.ndarray | None = None
    elev_m: np.ndarray | None = None
    soc_pct: np.ndarray | None = None
    p_hvac_w: np.ndarray | None = None
    grade: np.ndarray | None = None
    source: str = "unknown"
    name: str = "log"
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        """Length of the grid, s."""
        return float(len(self) / self.rate_hz)

    def slice_time(self, t0_s: float, t1_s: float) -> DriveLog:
        """The part with ``t0_s <= t < t1_s`` (times as in ``t_s``)."""
        sel = (self.t_s >= t0_s - 1e-9) & (self.t_s < t1_s - 1e-9)
        return self._take(sel)

    def _take(self, sel) -> DriveLog:
        def f(x):
            return None if x is None else x[sel]

        return replace(self, t_s=self.t_s[sel], v_ms=self.v_ms[sel], a_ms2=self.a_ms2[sel],
                       p_bat_w=self.p_bat_w[sel], valid=self.valid[sel], a_meas_ms2=f(self.a_meas_ms2),
                       elev_m=f(self.elev_m), soc_pct=f(self.soc_pct), p_hvac_w=f(self.p_hvac_w),
                       grade=f(self.grade), meta=dict(self.meta))

    def decimate(self, factor: int) -> DriveLog:
        """Block-average ``factor`` samples (drops the tail); ``valid`` is the AND over each block."""
        if factor <= 1:
            return self
        n = len(self) // factor
        if n < 1:
            raise ValueError(f"log of {len(self)} samples is too short to decimate by {factor}")

        def f(x, op=np.mean):
            return None if x is None else op(x[: n * factor].reshape(n, factor), axis=1)

        return replace(self, t_s=self.t_s[: n * factor : factor], v_ms=f(self.v_ms), a_ms2=f(self.a_ms2),
                       p_bat_w=f(self.p_bat_w), valid=f(self.valid, np.all), rate_hz=self.rate_hz / factor,
                       a_meas_ms2=f(self.a_meas_ms2), elev_m=f(self.elev_m), soc_pct=f(self.soc_pct),
                       p_hvac_w=f(self.p_hvac_w), grade=f(self.grade), meta=dict(self.meta))


def concat_logs(logs: list[DriveLog], name: str = "concat") -> DriveLog:
    """Join logs end to end (same rate); the join points are marked invalid so no window straddles them."""
    if not logs:
        raise ValueError("concat_logs needs at least one log")
    rate = logs[0].rate_hz
    if any(abs(lg.rate_hz - rate) > 1e-9 for lg in logs):
        raise ValueError("concat_logs: all logs must have the same rate_hz")
    valid = []
    for lg in logs:
        v = lg.valid.copy()
        v[:1] = False
        valid.append(v)
    n = sum(len(lg) for lg in logs)
    return DriveLog(t_s=np.arange(n) / rate, v_ms=np.concatenate([lg.v_ms for lg in logs]),
                    a_ms2=np.concatenate([lg.a_ms2 for lg in logs]),
                    p_bat_w=np.concatenate([lg.p_bat_w for lg in logs]), valid=np.concatenate(valid),
                    rate_hz=rate, source=logs[0].source, name=name)


# ---------------------------------------------------------------------------- reading
def _read_text(path: Path, encoding: str) -> str:
    raw = path.read_bytes()
    if raw[:2] == b"\x1f\x8b":
        raw = gzip.decompress(raw)
    return raw.decode(encoding)


def detect_format(header: str) -> str:
    """``tesla`` or ``bmw`` from a CSV header line; ValueError otherwise."""
    h = header.strip()
    if "Velocity [km/h]" in h and "Battery Current" in h:
        return "bmw"
    cols = [c.strip() for c in h.split(",")]
    if {"Time", "Speed", "BatteryPower"} <= set(cols):
        return "tesla"
    raise ValueError(
        f"unrecognised drive-log header {h[:120]!r}: expected the Tesla format (Time,Speed,BatteryPower,"
        "Acceleration; m/s, W) or the BMW i3 format (';'-separated, 'Velocity [km/h]', 'Battery Voltage [V]', "
        "'Battery Current [A]')")


def _table(text: str, sep: str) -> tuple[list[str], np.ndarray]:
    lines = text.splitlines()
    if len(lines) < 2:
        raise ValueError("drive log has a header but no data rows")
    header = [c.strip() for c in lines[0].split(sep)]
    body = "\n".join(ln for ln in lines[1:] if ln.strip())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = np.genfromtxt(io.StringIO(body), delimiter=sep, dtype=np.float64, invalid_raise=False)
    data = np.atleast_2d(data)
    if data.shape[1] < len(header):
        pad = np.full((data.shape[0], len(header) - data.shape[1]), np.nan)
        data = np.hstack([data, pad])
    return header, data[:, : len(header)]


def _col(header: list[str], data: np.ndarray, name: str, required: bool = True) -> np.ndarray | None:
    if name not in header:
        if required:
            raise ValueError(f"drive log lacks the column {name!r} (columns: {header})")
        return None
    return data[:, header.index(name)]


def load_log(path: str | Path, rate_hz: float = 10.0, max_gap_s: float = 2.0, accel: str = "derived",
             accel_window_s: float = 1.1, use_grade: bool = True, hvac: str = "keep") -> DriveLog:
    """Read a Tesla or BMW i3 log (format from its header) onto a uniform grid.

    Parameters
    ----------
    path : file, optionally ``.gz``
    rate_hz : grid rate, Hz
    max_gap_s : NaN holes or time gaps longer than this (s) are flagged invalid instead of bridged
    accel : ``derived`` (Savitzky-Golay dv/dt, default) or ``measured`` (the log's column)
    accel_window_s : Savitzky-Golay window for the derived acceleration, s
    use_grade : when the log has elevation, add ``g * grade`` to the acceleration (grade from smoothed dz/ds)
    hvac : ``keep`` (default: cabin heating/AC stays in the battery power, i.e. in the estimated P_aux, as in
        the paper) or ``subtract`` (BMW logs only: remove the logged heating + AC power, so P_aux is the base
        load; winter trips with transient heater peaks then fit far better)

    Raises
    ------
    ValueError
        unknown header, missing/all-NaN column, implausible units, too few samples.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"drive log {path} does not exist")
    if accel not in ("derived", "measured"):
        raise ValueError(f"accel must be 'derived' or 'measured', not {accel!r}")
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    if hvac not in ("keep", "subtract"):
        raise ValueError(f"hvac must be 'keep' or 'subtract', not {hvac!r}")
    text = _read_text(path, "latin-1")
    first = text.split("\n", 1)[0]
    fmt = detect_format(first)
    name = path.name.split(".")[0]
    if fmt == "tesla":
        header, data = _table(text, ",")
        t = _col(header, data, "Time")
        v = _col(header, data, "Speed")
        p = _col(header, data, "BatteryPower")
        a = _col(header, data, "Acceleration", required=False)
        elev = soc = p_hvac = None
        speed_unit = "m/s"
    else:
        header, data = _table(text, ";")
        t = _col(header, data, "Time [s]")
        v_kmh = _col(header, data, "Velocity [km/h]")
        u = _col(header, data, "Battery Voltage [V]")
        i = _col(header, data, "Battery Current [A]")
        a = _col(header, data, "Longitudinal Acceleration [m/s^2]", required=False)
        elev = _col(header, data, "Elevation [m]", required=False)
        soc = _col(header, data, "SoC [%]", required=False)
        heat = _col(header, data, "Heating Power CAN [kW]", required=False)
        ac = _col(header, data, "AirCon Power [kW]", required=False)
        p_hvac = None if heat is None else 1000.0 * (heat + (0.0 if ac is None else ac))
        v = v_kmh / KMH_PER_MS
        p = -u * i
        speed_unit = "km/h"
    cols = {"time": t, "speed": v, "battery power": p}
    for k, x in cols.items():
        if not np.any(np.isfinite(x)):
            raise ValueError(f"{path.name}: the {k} column is all NaN/empty")
    if hvac == "subtract":
        if p_hvac is None:
            raise ValueError(f"{path.name}: hvac='subtract' needs the BMW 'Heating Power CAN [kW]' column")
        p = p - p_hvac
    log = resample(t, v, p, a_meas=a, elev=elev, soc=soc, rate_hz=rate_hz, max_gap_s=max_gap_s, accel=accel,
                   accel_window_s=accel_window_s, use_grade=use_grade, source=fmt, name=name,
                   speed_unit=speed_unit, hvac_w=p_hvac)
    log.meta["hvac"] = hvac
    return log


def _interp_channel(tg: np.ndarray, t: np.ndarray, x: np.ndarray, max_gap_s: float):
    """Interpolate ``x(t)`` onto ``tg``; returns values and a mask of grid points inside long holes."""
    ok = np.isfinite(x)
    if ok.sum() < 2:
        return np.zeros_like(tg), np.zeros(tg.shape, dtype=bool)
    tt, xx = t[ok], x[ok]
    val = np.interp(tg, tt, xx)
    j = np.clip(np.searchsorted(tt, tg), 1, tt.size - 1)
    gap = tt[j] - tt[j - 1]
    good = (gap <= max_gap_s + 1e-9) | np.isclose(tg, tt[j]) | np.isclose(tg, tt[j - 1])
    good &= (tg >= tt[0] - 1e-9) & (tg <= tt[-1] + 1e-9)
    return val, good


def resample(t, v, p, a_meas=None, elev=None, soc=None, rate_hz: float = 10.0, max_gap_s: float = 2.0,
             accel: str = "derived", accel_window_s: float = 1.1, use_grade: bool = True, source: str = "unknown",
             name: str = "log", speed_unit: str = "m/s", hvac_w=None) -> DriveLog:
    """Raw samples (seconds, m/s, W, ...) -> :class:`DriveLog` on a uniform grid. See :func:`load_log`."""
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    if not (t.shape == v.shape == p.shape):
        raise ValueError(f"time/speed/power lengths differ: {t.shape}, {v.shape}, {p.shape}")
    for k, x in {"time": t, "speed": v, "battery power": p}.items():
        if not np.any(np.isfinite(x)):
            raise ValueError(f"{name}: the {k} column is all NaN/empty")
    keep = np.isfinite(t)
    idx = np.flatnonzero(keep)
    # drop non-increasing time stamps (duplicates, clock jumps back)
    tk = t[idx]
    mono = np.concatenate([[True], tk[1:] > np.maximum.accumulate(tk)[:-1]])
    idx = idx[mono]
    if idx.size < 4:
        raise ValueError(f"{name}: only {idx.size} usable time stamps; a drive log needs many samples")
    t, v, p = t[idx], v[idx], p[idx]
    a_meas = None if a_meas is None else np.asarray(a_meas, dtype=np.float64)[idx]
    elev = None if elev is None else np.asarray(elev, dtype=np.float64)[idx]
    soc = None if soc is None else np.asarray(soc, dtype=np.float64)[idx]
    hvac_w = None if hvac_w is None else np.asarray(hvac_w, dtype=np.float64)[idx]
    vmax = np.nanmax(v)
    if speed_unit == "m/s" and vmax > MAX_PLAUSIBLE_SPEED_MS:
        raise ValueError(
            f"{name}: speed column reaches {vmax:.1f}, implausible in m/s ({vmax * KMH_PER_MS:.0f} km/h); "
            "it looks like km/h - convert it to m/s (divide by 3.6)")
    if np.nanmin(v) < -0.5:
        raise ValueError(f"{name}: negative speeds down to {np.nanmin(v):.2f} m/s; expected speed >= 0")
    if a_meas is not None and np.sum(np.isfinite(a_meas)) > 50:
        _check_speed_units(t, v, a_meas, name, speed_unit)
    dt = 1.0 / rate_hz
    tg = t[0] + np.arange(int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1) * dt
    vg, okv = _interp_channel(tg, t, v, max_gap_s)
    pg, okp = _interp_channel(tg, t, p, max_gap_s)
    valid = okv & okp
    vg = np.maximum(vg, 0.0)

    def opt(x):
        if x is None or np.sum(np.isfinite(x)) < 2:
            return None
        return _interp_channel(tg, t, x, max_gap_s)[0]

    ag_meas, eg, sg, hg = opt(a_meas), opt(elev), opt(soc), opt(hvac_w)
    win = max(5, int(round(accel_window_s * rate_hz)) | 1)
    if tg.size > win:
        a_der = savgol_filter(vg, win, 2, deriv=1, delta=dt)
    else:
        a_der = np.gradient(vg, dt)
    if accel == "measured":
        if ag_meas is None:
            raise ValueError(f"{name}: accel='measured' but the log has no acceleration column")
        a_use = ag_meas
    else:
        a_use = a_der
    grade = None
    if use_grade and eg is not None and np.ptp(eg) > 0:
        grade = road_grade(vg, eg, dt)
        a_use = a_use + G_M_S2 * grade
    return DriveLog(t_s=tg - tg[0], v_ms=vg, a_ms2=a_use, p_bat_w=pg, valid=valid, rate_hz=rate_hz,
                    a_meas_ms2=ag_meas, elev_m=eg, soc_pct=sg, p_hvac_w=hg, grade=grade, source=source, name=name)


def _check_speed_units(t, v, a_meas, name: str, speed_unit: str) -> None:
    """Compare dv/dt (speed already converted to m/s) with the logged acceleration: a ratio near 3.6 means the
    speed column is km/h labelled m/s (ValueError); near 1/3.6 means m/s in a km/h column (ValueError)."""
    ok0 = np.isfinite(v) & np.isfinite(t)
    if ok0.sum() < 50:
        return
    dv = np.gradient(np.interp(t, t[ok0], v[ok0]), t)
    sm = max(1, int(round(1.0 / max(np.median(np.diff(t)), 1e-3))))
    kern = np.ones(sm) / sm
    dv, am = np.convolve(dv, kern, mode="same"), np.convolve(np.nan_to_num(a_meas), kern, mode="same")
    ok = np.isfinite(a_meas) & (np.abs(am) > 0.3)
    if ok.sum() < 50:
        return
    ratio = float(np.sum(dv[ok] * am[ok]) / np.sum(am[ok] ** 2))
    if 2.8 < ratio < 4.6:
        raise ValueError(f"{name}: dv/dt is {ratio:.1f}x the acceleration column; the speed column ({speed_unit}) "
                         "looks like km/h - convert it to m/s (divide by 3.6)")
    if 0.2 < ratio < 0.36:
        raise ValueError(f"{name}: dv/dt is {ratio:.2f}x the acceleration column; the speed column "
                         f"({speed_unit}) looks 3.6x too small (m/s where km/h is expected?)")


def road_grade(v_ms: np.ndarray, elev_m: np.ndarray, dt_s: float, smooth_m: float = 200.0,
               max_grade: float = 0.15) -> np.ndarray:
    """Road grade dz/ds (-) from speed and (quantised) elevation, smoothed over ``smooth_m`` of distance.

    Elevation is re-sampled over distance (s = cumulative v dt), smoothed with a moving average of
    ``smooth_m`` metres, differentiated and mapped back to time; clipped to +-``max_grade``.
    """
    s = np.concatenate([[0.0], np.cumsum(v_ms[1:] * dt_s)])
    if s[-1] < 2 * smooth_m:
        return np.zeros_like(v_ms)
    ds = 5.0
    sg = np.arange(0.0, s[-1], ds)
    # elevation as a function of distance: average over samples at the same distance (stops)
    su, inv = np.unique(s, return_inverse=True)
    zu = np.bincount(inv, weights=elev_m) / np.bincount(inv)
    zg = np.interp(sg, su, zu)
    k = max(3, int(smooth_m / ds))
    kern = np.ones(k) / k
    zpad = np.concatenate([np.full(k, zg[0]), zg, np.full(k, zg[-1])])
    zs = np.convolve(zpad, kern, mode="same")[k:-k]
    gr = np.gradient(zs, ds)
    return np.clip(np.interp(s, sg, gr), -max_grade, max_grade)


def check_window(log: DriveLog, min_duration_s: float = 120.0) -> None:
    """Raise ValueError when a window cannot identify the parameters (too short, too few valid samples,
    constant speed, no driving)."""
    dur = log.duration_s
    if dur < min_duration_s:
        raise ValueError(f"{log.name}: window of {dur:.0f} s is too short; parameter estimation needs at least "
                         f"{min_duration_s:.0f} s (about 15 min is recommended)")
    nv = int(log.valid.sum())
    if nv < 0.5 * len(log):
        raise ValueError(f"{log.name}: only {nv} of {len(log)} samples are valid (long gaps or NaNs)")
    v = log.v_ms[log.valid]
    if v.max() < 2.0:
        raise ValueError(f"{log.name}: the vehicle barely moves (max speed {v.max():.2f} m/s); nothing to fit")
    if np.std(v) < 0.5 and np.std(log.a_ms2[log.valid]) < 0.05:
        raise ValueError(
            f"{log.name}: speed is (nearly) constant (std {np.std(v):.2f} m/s): mass, efficiency and regen "
            "are not identifiable without accelerations and decelerations")
