"""Baseline: plain bounded least squares of the same battery-power equation (no operator, no priors).

``min_theta sum_t (P_data(t) - P_bat(v(t), a(t), sin_alpha(t); theta))^2`` over valid samples (sin_alpha = 0
without a road grade), theta inside
:data:`~vega_core.pino.space.PARAM_RANGES`, started from the middle of the ranges (scipy trust-region
reflective). Along the exact (m, eta, Cd, 1/mu) scaling degeneracy the solver stops wherever it lands, so its
m / eta / mu / Cd are individually arbitrary even when its power fit is good.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from vega_core.energy.physics import battery_power_w
from vega_core.pino.logs import DriveLog
from vega_core.pino.space import HI, LO, as_dict


def fit_metrics(p_pred_w: np.ndarray, p_data_w: np.ndarray, mask: np.ndarray | None = None) -> dict[str, float]:
    """Battery-power fit: ``{"mae_w", "rmse_w", "r2", "n"}`` over ``mask`` (shape (T,) each)."""
    p_pred_w = np.asarray(p_pred_w, dtype=np.float64)
    p_data_w = np.asarray(p_data_w, dtype=np.float64)
    if mask is None:
        mask = np.ones(p_data_w.shape, dtype=bool)
    e = (p_pred_w - p_data_w)[mask]
    y = p_data_w[mask]
    if e.size == 0:
        raise ValueError("fit_metrics: no valid samples")
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return {"mae_w": float(np.mean(np.abs(e))), "rmse_w": float(np.sqrt(np.mean(e**2))),
            "r2": float(1.0 - np.sum(e**2) / ss_tot) if ss_tot > 0 else float("nan"), "n": int(e.size)}


def log_power(theta: np.ndarray, log: DriveLog, area_m2: float) -> np.ndarray:
    """Predicted battery power of a log, W, shape (T,), for parameters ``theta`` (6,); with the grade term
    when the log has a road grade (``log.sin_alpha``), flat (the paper) otherwise."""
    cd, crr, m, paux, eta, mu = (float(x) for x in theta)
    return battery_power_w(log.v_ms, log.a_ms2, cd, crr, m, area_m2, paux, eta, mu, sin_alpha=log.sin_alpha)


def least_squares_fit(logs: DriveLog | list[DriveLog], area_m2: float, x0: np.ndarray | None = None) -> dict:
    """Fit the six parameters to one or several logs (shared parameters).

    Returns
    -------
    dict with ``theta`` (6,), ``params`` (name -> value) and ``fit`` (train metrics).
    """
    logs = [logs] if isinstance(logs, DriveLog) else list(logs)
    if area_m2 <= 0:
        raise ValueError(f"frontal area must be > 0 m^2, got {area_m2}")
    x0 = 0.5 * (LO + HI) if x0 is None else np.clip(np.asarray(x0, dtype=np.float64), LO, HI)
    scale = HI - LO

    def resid(z):
        th = LO + z * scale
        return np.concatenate([(log_power(th, lg, area_m2) - lg.p_bat_w)[lg.valid] / 1000.0 for lg in logs])

    sol = least_squares(resid, (x0 - LO) / scale, bounds=(0.0, 1.0), method="trf", x_scale=1.0)
    theta = LO + sol.x * scale
    pred = np.concatenate([log_power(theta, lg, area_m2) for lg in logs])
    data = np.concatenate([lg.p_bat_w for lg in logs])
    mask = np.concatenate([lg.valid for lg in logs])
    return {"theta": theta, "params": as_dict(theta), "fit": fit_metrics(pred, data, mask)}
