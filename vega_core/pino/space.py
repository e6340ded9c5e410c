"""The six estimated parameters, their physical ranges and the unit-cube coordinates the operator works in.

Each parameter ``theta_k`` is mapped to ``z_k = (theta_k - lo_k) / (hi_k - lo_k)`` in (0, 1); the operator outputs
logits ``u`` and ``z = sigmoid(u)``, so every estimate is inside its range by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the estimated parameters, in the paper's order (Cd, Crr, m, P_aux, eta, mu)
PARAM_NAMES: tuple[str, ...] = ("Cd", "Crr", "m_kg", "P_aux_w", "eta", "mu")


@dataclass(frozen=True)
class ParamRange:
    """Closed physical range of one parameter.

    Attributes
    ----------
    lo : float   lower bound (SI unit of the parameter)
    hi : float   upper bound
    why : str    the reason for the range (documentation)
    """

    lo: float
    hi: float
    why: str


#: physical ranges (document in ``vega_core/pino/__init__.py``)
PARAM_RANGES: dict[str, ParamRange] = {
    "Cd": ParamRange(0.15, 0.50, "production cars: ~0.20 (streamlined EV sedans) to ~0.45 (boxy SUVs/vans)"),
    "Crr": ParamRange(0.004, 0.020, "low-rolling-resistance EV tyres ~0.006-0.010; winter/worn/soft up to 0.02"),
    "m_kg": ParamRange(800.0, 3500.0, "smallest EVs ~900 kg curb to heavy SUVs/pickups with payload"),
    "P_aux_w": ParamRange(0.0, 8000.0, "electronics ~0.3 kW; full cabin heating in winter up to ~6-7 kW"),
    "eta": ParamRange(0.60, 0.98, "battery-to-wheel traction efficiency (inverter, motor, gearbox)"),
    "mu": ParamRange(0.20, 0.95, "share of negative wheel power recovered into the battery"),
}

LO = np.array([PARAM_RANGES[k].lo for k in PARAM_NAMES])  #: shape (6,)
HI = np.array([PARAM_RANGES[k].hi for k in PARAM_NAMES])  #: shape (6,)


def to_unit(theta: np.ndarray) -> np.ndarray:
    """Parameters, shape (..., 6), SI -> unit-cube coordinates z, shape (..., 6)."""
    return (np.asarray(theta, dtype=np.float64) - LO) / (HI - LO)


def from_unit(z):
    """Unit-cube coordinates, shape (..., 6) (numpy or torch) -> parameters in SI, shape (..., 6)."""
    if hasattr(z, "new_tensor"):
        return z.new_tensor(LO) + z * z.new_tensor(HI - LO)
    return LO + np.asarray(z) * (HI - LO)


def as_dict(theta) -> dict[str, float]:
    """Shape (6,) -> ``{"Cd": ..., ...}``."""
    return {k: float(x) for k, x in zip(PARAM_NAMES, np.asarray(theta, dtype=np.float64), strict=True)}


def as_array(d: dict) -> np.ndarray:
    """``{"Cd": ..., ...}`` -> shape (6,)."""
    return np.array([float(d[k]) for k in PARAM_NAMES])


def check_in_range(theta: np.ndarray) -> None:
    """ValueError naming every parameter outside its range."""
    bad = [f"{k}={x:g} not in [{PARAM_RANGES[k].lo:g}, {PARAM_RANGES[k].hi:g}]"
           for k, x in zip(PARAM_NAMES, theta, strict=True) if not PARAM_RANGES[k].lo <= x <= PARAM_RANGES[k].hi]
    if bad:
        raise ValueError("parameters out of range: " + "; ".join(bad))
