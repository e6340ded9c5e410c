"""Synthetic drives with known parameters: realistic speed profiles -> battery power from the physics model.

Speed profile: a sequence of phases (urban stop-and-go, suburban, highway), each with target speeds that
change every 8-60 s (urban: stops of 3-30 s); the car tracks the target with a bounded, jerk-limited
acceleration (first-order lag, 0.8 s). Measurements: speed + N(0, ``speed_noise_ms``) (then the *same*
pipeline as a real log: Savitzky-Golay acceleration), battery power from the true (v, a) through
:func:`vega_core.energy.physics.battery_power_w` plus N(0, ``power_noise_w`` + ``power_noise_rel`` |P|).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vega_core.energy.physics import battery_power_w
from vega_core.pino.logs import DriveLog, resample
from vega_core.pino.space import PARAM_NAMES

#: reference cars for recovery tests: the six parameters plus the fixed frontal area A (m^2)
CARS: dict[str, dict[str, float]] = {
    "model3": {"Cd": 0.23, "Crr": 0.0095, "m_kg": 1950.0, "P_aux_w": 1000.0, "eta": 0.85, "mu": 0.72,
               "A_m2": 2.22},
    "suv": {"Cd": 0.33, "Crr": 0.0115, "m_kg": 2650.0, "P_aux_w": 1600.0, "eta": 0.82, "mu": 0.62,
            "A_m2": 2.85},
    "i3": {"Cd": 0.29, "Crr": 0.0085, "m_kg": 1400.0, "P_aux_w": 700.0, "eta": 0.88, "mu": 0.70,
           "A_m2": 2.38},
}

#: sampling box for training cars (inside :data:`~vega_core.pino.space.PARAM_RANGES`)
TRAIN_BOX: dict[str, tuple[float, float]] = {
    "Cd": (0.20, 0.42), "Crr": (0.0055, 0.015), "m_kg": (1000.0, 3000.0), "P_aux_w": (150.0, 5000.0),
    "eta": (0.72, 0.95), "mu": (0.35, 0.90), "A_m2": (1.9, 3.0),
}


@dataclass(frozen=True)
class DriveConfig:
    """Synthetic drive settings.

    Attributes
    ----------
    duration_s : float       length, s
    rate_hz : float          sampling rate, Hz
    p_urban : float          probability of an urban phase (else suburban/highway half-half)
    speed_noise_ms : float   white speed-measurement noise, m/s
    power_noise_w : float    white battery-power noise, W
    power_noise_rel : float  extra power noise proportional to |P| (-)
    """

    duration_s: float = 900.0
    rate_hz: float = 10.0
    p_urban: float = 0.5
    speed_noise_ms: float = 0.03
    power_noise_w: float = 150.0
    power_noise_rel: float = 0.02


def speed_profile(rng: np.random.Generator, cfg: DriveConfig) -> tuple[np.ndarray, np.ndarray]:
    """True speed (m/s) and acceleration (m/s^2), shape (T,) each."""
    dt = 1.0 / cfg.rate_hz
    n = int(round(cfg.duration_s * cfg.rate_hz))
    v = np.zeros(n)
    a = np.zeros(n)
    vt, a_max, d_max, t_next, kind = 0.0, 2.0, 2.5, 0, "urban"
    phase_end = 0
    vi, ai = float(rng.uniform(0, 15)), 0.0
    for i in range(n):
        if i >= phase_end:
            r = rng.random()
            kind = "urban" if r < cfg.p_urban else ("suburban" if r < cfg.p_urban + (1 - cfg.p_urban) / 2
                                                    else "highway")
            phase_end = i + int(rng.uniform(90, 300) * cfg.rate_hz)
            t_next = i
        if i >= t_next:
            if kind == "urban":
                stop = rng.random() < 0.35
                vt = 0.0 if stop else rng.uniform(15, 60) / 3.6
                t_next = i + int((rng.uniform(3, 30) if stop else rng.uniform(8, 40)) * cfg.rate_hz)
            elif kind == "suburban":
                vt = rng.uniform(45, 90) / 3.6
                t_next = i + int(rng.uniform(10, 60) * cfg.rate_hz)
            else:
                vt = rng.uniform(85, 135) / 3.6
                t_next = i + int(rng.uniform(15, 60) * cfg.rate_hz)
            a_max = rng.uniform(0.8, 2.8)
            d_max = rng.uniform(1.0, 3.2)
        a_cmd = float(np.clip(0.5 * (vt - vi), -d_max, a_max))
        ai += (a_cmd - ai) * dt / 0.8
        vi = max(0.0, vi + ai * dt)
        if vi == 0.0 and ai < 0:
            ai = 0.0
        v[i], a[i] = vi, ai
    a = np.gradient(v, dt)
    return v, a


def sample_car(rng: np.random.Generator) -> dict[str, float]:
    """A random car from :data:`TRAIN_BOX` (uniform)."""
    return {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in TRAIN_BOX.items()}


def synthetic_drive(car: dict[str, float] | str, seed: int = 0, cfg: DriveConfig | None = None) -> DriveLog:
    """One synthetic :class:`DriveLog`; ``meta`` holds ``theta`` (shape (6,), SI) and ``A_m2``."""
    cfg = cfg or DriveConfig()
    car = dict(CARS[car]) if isinstance(car, str) else dict(car)
    rng = np.random.default_rng(seed)
    v, a = speed_profile(rng, cfg)
    p = battery_power_w(v, a, car["Cd"], car["Crr"], car["m_kg"], car["A_m2"], car["P_aux_w"], car["eta"],
                        car["mu"])
    p_meas = p + rng.normal(0, 1, p.size) * (cfg.power_noise_w + cfg.power_noise_rel * np.abs(p))
    v_meas = np.maximum(v + rng.normal(0, cfg.speed_noise_ms, v.size), 0.0)
    t = np.arange(v.size) / cfg.rate_hz
    log = resample(t, v_meas, p_meas, rate_hz=cfg.rate_hz, source="synthetic", name=f"synthetic-{seed}")
    log.meta.update(theta=np.array([car[k] for k in PARAM_NAMES]), A_m2=car["A_m2"])
    return log
