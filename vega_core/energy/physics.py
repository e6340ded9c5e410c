"""The one source of truth for VEGA's physics: battery power, segment energy, SoC and charging time.

SI units inside (m, s, kg, W, J); km, km/h and kWh only where a name says so. Every function accepts
numpy arrays (vectorised over edges or time samples) and, where noted, torch tensors (PINO training).

Equations (paper, Sec. IV)
--------------------------
P_m   = 1/2 rho A Cd v^3 + Crr m g v + m a v                           (mechanical power, W)
P_bat = [P_m]+ / eta - mu [-P_m]+ + P_aux                              (battery power, W; > 0 discharge)
P_seg = (1/2 rho A Cd v^3 + Crr m g v) / eta + P_aux                    (constant-speed segment power, W)
E_ij  = P_seg(v_ij) * (d_ij / v_ij) / 3.6e6                              (segment energy, kWh)
b'    = b - 100 E / B                                                    (SoC after a move, %)
T_cum(b) = w . [b, b^2, b^3, b^4, b^5]   (minutes);  T_chg(b1->b2) = T_cum(b2) - T_cum(b1)
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

RHO_AIR_KG_M3 = 1.225  #: air density, kg/m^3 (paper)
G_M_S2 = 9.81  #: gravitational acceleration, m/s^2 (paper)
J_PER_KWH = 3.6e6  #: joules per kWh
KMH_PER_MS = 3.6  #: km/h per m/s


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of one vehicle.

    Attributes
    ----------
    Cd : float       aerodynamic drag coefficient (-)
    Crr : float      rolling-resistance coefficient (-)
    m_kg : float     mass including payload (kg)
    A_m2 : float     frontal area (m^2), a fixed per-vehicle constant
    P_aux_w : float  auxiliary load, HVAC and electronics (W)
    eta : float      drivetrain efficiency for traction, (0, 1]
    mu : float       regenerative recovery factor, [0, 1]
    battery_kwh : float  usable battery capacity B (kWh)
    name : str       label for reports
    dc_max_kw : float or None  the vehicle's DC fast-charging maximum, kW (optional; None: the charging
                     curve alone limits the power; see :mod:`vega_core.energy.charging`)
    """

    Cd: float
    Crr: float
    m_kg: float
    A_m2: float
    P_aux_w: float
    eta: float
    mu: float
    battery_kwh: float
    name: str = "custom"
    dc_max_kw: float | None = None

    def __post_init__(self) -> None:
        checks = {
            "Cd": 0.0 < self.Cd < 2.0,
            "Crr": 0.0 < self.Crr < 0.1,
            "m_kg": 100.0 < self.m_kg < 50000.0,
            "A_m2": 0.1 < self.A_m2 < 20.0,
            "P_aux_w": 0.0 <= self.P_aux_w < 50000.0,
            "eta": 0.0 < self.eta <= 1.0,
            "mu": 0.0 <= self.mu <= 1.0,
            "battery_kwh": 0.5 < self.battery_kwh < 1000.0,
            "dc_max_kw": self.dc_max_kw is None or 1.0 <= self.dc_max_kw <= 2000.0,
        }
        bad = [f"{k}={getattr(self, k)!r}" for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"implausible vehicle parameters: {', '.join(bad)}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> VehicleParams:
        """Build from a dict; unknown keys are rejected, ``name`` optional; values must be finite numbers."""
        if not isinstance(d, dict):
            raise ValueError(f"vehicle parameters must be a JSON object like {{\"Cd\": 0.23, ...}}, "
                             f"got a {_json_kind(d)} {str(d)[:60]!r}")
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown vehicle parameter(s) {sorted(unknown)}; expected {sorted(names)}")
        missing = names - set(d) - {"name", "dc_max_kw"}
        if missing:
            raise ValueError(f"missing vehicle parameter(s) {sorted(missing)}")
        bad = []
        for k, v in d.items():
            if k == "name":
                if not isinstance(v, str):
                    bad.append(f"name={v!r} (expected a string)")
            elif k == "dc_max_kw" and v is None:
                continue
            elif isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                bad.append(f"{k}={v!r} (expected a number)")
            elif not math.isfinite(v):
                bad.append(f"{k}={v!r} (expected a finite number)")
        if bad:
            raise ValueError(f"bad vehicle parameter value(s): {', '.join(bad)}; fix the vehicle file")
        return cls(**{k: (v if k == "name" or v is None else float(v)) for k, v in d.items()})

    def with_(self, **changes) -> VehicleParams:
        return replace(self, **changes)


# ---------------------------------------------------------------------------- presets
PRESETS_FILE = Path(__file__).resolve().parents[2] / "assets" / "vehicles.json"


def list_presets() -> list[str]:
    return list(json.loads(PRESETS_FILE.read_text())["presets"].keys())


def _json_kind(x) -> str:
    """The JSON name of a parsed value's type (for messages)."""
    if x is None:
        return "null"
    for t, name in ((bool, "boolean"), (str, "string"), (list, "array"), (dict, "object"), ((int, float), "number")):
        if isinstance(x, t):
            return name
    return type(x).__name__


def load_vehicle(spec: str | Path | None = None) -> VehicleParams:
    """A preset name from ``assets/vehicles.json`` or a path to a JSON file.

    The JSON file may be a flat parameter dict, ``{"vehicle": {...}}`` or ``{"params": {...}}`` (the
    output of ``vega pino estimate --save-vehicle``). Default: the paper's PINO estimate.
    """
    presets = json.loads(PRESETS_FILE.read_text())["presets"]
    spec = spec or "model3-pino"
    if str(spec) in presets:
        d = dict(presets[str(spec)])
        d.pop("notes", None)
        d.pop("source", None)
        return VehicleParams.from_dict(d)
    p = Path(spec)
    if not p.is_file():
        raise ValueError(f"unknown vehicle {str(spec)!r}: use a preset ({', '.join(presets)}) or a JSON file")
    try:
        d = json.loads(p.read_text(encoding="utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"vehicle file {p} is not valid JSON ({exc}): give a JSON object of vehicle "
                         "parameters (see assets/vehicles.json)") from exc
    except OSError as exc:
        raise ValueError(f"cannot read vehicle file {p}: {exc.strerror or exc}") from exc
    if not isinstance(d, dict):
        raise ValueError(f"vehicle file {p} holds a JSON {_json_kind(d)}, not an object of vehicle parameters "
                         "like {\"Cd\": 0.23, \"Crr\": 0.01, ...} (see assets/vehicles.json)")
    for key in ("vehicle", "params"):
        if isinstance(d.get(key), dict) and "Cd" in d[key]:
            d = d[key]
            break
    d = {k: v for k, v in d.items() if k not in ("notes", "source")}
    d.setdefault("name", p.stem)
    return VehicleParams.from_dict(d)


# ---------------------------------------------------------------------------- power equations
def _pos(x):
    """[x]+ for numpy arrays, floats or torch tensors."""
    if hasattr(x, "clamp"):
        return x.clamp(min=0.0)
    return np.maximum(x, 0.0)


def mechanical_power_w(v_ms, a_ms2, Cd, Crr, m_kg, A_m2):
    """Mechanical power at the wheels on flat road, W (``P_m``). numpy or torch."""
    return 0.5 * RHO_AIR_KG_M3 * A_m2 * Cd * v_ms**3 + Crr * m_kg * G_M_S2 * v_ms + m_kg * a_ms2 * v_ms


def battery_power_from_mech_w(p_mech_w, eta, mu, P_aux_w):
    """Battery power from mechanical power, W: ``[P_m]+/eta - mu [-P_m]+ + P_aux`` (> 0 discharge)."""
    return _pos(p_mech_w) / eta - mu * _pos(-p_mech_w) + P_aux_w


def battery_power_w(v_ms, a_ms2, Cd, Crr, m_kg, A_m2, P_aux_w, eta, mu):
    """Instantaneous battery power, W (paper eq. P_bat). numpy or torch."""
    return battery_power_from_mech_w(mechanical_power_w(v_ms, a_ms2, Cd, Crr, m_kg, A_m2), eta, mu, P_aux_w)


def vehicle_battery_power_w(vp: VehicleParams, v_ms, a_ms2):
    """:func:`battery_power_w` with a :class:`VehicleParams`."""
    return battery_power_w(v_ms, a_ms2, vp.Cd, vp.Crr, vp.m_kg, vp.A_m2, vp.P_aux_w, vp.eta, vp.mu)


def segment_power_w(vp: VehicleParams, v_ms):
    """Constant-speed, flat-road battery power, W (paper eq. P_seg)."""
    return (0.5 * RHO_AIR_KG_M3 * vp.A_m2 * vp.Cd * v_ms**3 + vp.Crr * vp.m_kg * G_M_S2 * v_ms) / vp.eta \
        + vp.P_aux_w


def segment_energy_kwh(vp: VehicleParams, length_km, speed_kmh):
    """Energy of driving ``length_km`` at constant ``speed_kmh``, kWh (paper eq. E_ij). Vectorised."""
    v_ms = np.asarray(speed_kmh, dtype=np.float64) / KMH_PER_MS
    dt_s = np.asarray(length_km, dtype=np.float64) * 1000.0 / v_ms
    return segment_power_w(vp, v_ms) * dt_s / J_PER_KWH


def soc_after_move_pct(soc_pct, energy_kwh, battery_kwh):
    """SoC after using ``energy_kwh``: ``b - 100 E / B`` (%)."""
    return soc_pct - 100.0 * np.asarray(energy_kwh) / battery_kwh


def energy_to_soc_pct(energy_kwh, battery_kwh):
    """SoC points (%) that ``energy_kwh`` represents for a battery of ``battery_kwh``."""
    return 100.0 * np.asarray(energy_kwh) / battery_kwh


# ---------------------------------------------------------------------------- charging
# The charge model (vehicle curves, site power, the 5 % action) lives in vega_core.energy.charging;
# re-exported here so ``physics.DEFAULT_CHARGING_CURVE`` etc. keep working.
from vega_core.energy.charging import (  # noqa: E402, F401
    CHARGE_CAP_PCT,
    CHARGE_STEP_PCT,
    DEFAULT_CHARGING_CURVE,
    PolynomialChargingCurve,
    TabulatedChargingCurve,
    charge_step,
)
