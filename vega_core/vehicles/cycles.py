"""EPA dynamometer cycles through the physics model: battery and wall energy per 100 miles.

A cycle is a 1 Hz speed trace ``v_k`` (m/s) at times ``t_k`` (s), with a grade when the file gives one (the EPA
UDDS and HWFET are flat: ``cycGrade`` 0). Step ``k`` (``t_{k-1} -> t_k``) is driven at the mean speed
``vbar = (v_{k-1} + v_k) / 2`` with the constant acceleration ``a = (v_k - v_{k-1}) / dt``, so it covers exactly
``vbar dt`` metres, and draws the battery power of :func:`vega_core.energy.physics.battery_power_w` (eq. P_bat:
traction through ``eta``, braking recovered through ``mu``, ``P_aux`` throughout, grade term when given):

    E_battery = sum_k P_bat(vbar_k, a_k, sin alpha_k) dt_k,      E_wall = E_battery / charger_efficiency.

At constant speed ``v`` on a flat road this is the closed form ``(F(v) v / eta + P_aux) T`` with
``F(v) = Crr m g + 1/2 rho Cd A v^2`` (the tests check it). The EPA tests run with climate control off, so
:func:`validate` takes the auxiliary load of the test, :data:`vega_core.vehicles.rules.TEST_AUX_W`, not the
vehicle's planning ``P_aux``. Nothing is fitted to any published rating.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vega_core.energy import physics
from vega_core.energy.physics import J_PER_KWH, VehicleParams

M_PER_MILE = 1609.344  #: metres per mile
#: the cycles ``vega vehicles validate`` runs (name -> file of the ``cycles-epa`` source)
CYCLES = {"udds": "udds.csv", "hwfet": "hwfet.csv"}
#: EPA city/highway weighting of the combined figure (55 % city, 45 % highway)
CITY_WEIGHT = 0.55


@dataclass(frozen=True)
class Cycle:
    """A drive schedule: times (s), speeds (m/s), grades (rise/run, -)."""

    name: str
    t_s: np.ndarray
    v_ms: np.ndarray
    grade: np.ndarray

    @property
    def distance_m(self) -> float:
        return float(np.sum(0.5 * (self.v_ms[1:] + self.v_ms[:-1]) * np.diff(self.t_s)))

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])


def read_cycle(path: str | Path, name: str | None = None) -> Cycle:
    """A FASTSim-format cycle CSV (columns ``cycSecs`` s, ``cycMps`` m/s, optional ``cycGrade``)."""
    path = Path(path)
    t, v, g = [], [], []
    with open(path, newline="", encoding="utf-8-sig") as f:  # the WLTC file starts with a byte-order mark
        for line, r in enumerate(csv.DictReader(f), start=2):
            try:
                t.append(float(r["cycSecs"]))
                v.append(float(r["cycMps"]))
                g.append(float(r.get("cycGrade") or 0.0))
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"{path}: line {line} is not a cycle row (cycSecs, cycMps, cycGrade): {exc}") from exc
    return make_cycle(name or path.stem, t, v, g)


def make_cycle(name: str, t_s, v_ms, grade=None) -> Cycle:
    """A validated :class:`Cycle` (increasing times, finite non-negative speeds)."""
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(v_ms, dtype=np.float64)
    g = np.zeros_like(v) if grade is None else np.asarray(grade, dtype=np.float64)
    if t.ndim != 1 or t.size < 2 or v.shape != t.shape or g.shape != t.shape:
        raise ValueError(f"cycle {name!r}: times, speeds and grades must be 1-D arrays of one length >= 2")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(v)) or np.any(v < 0) or not np.all(np.isfinite(g)):
        raise ValueError(f"cycle {name!r}: times must increase and speeds be finite and >= 0")
    return Cycle(name, t, v, g)


def load_cycle(name: str) -> Cycle:
    """One of :data:`CYCLES`, from the ``cycles-epa`` source (``VEGA_MIRROR``; size + sha256 checked)."""
    from vega_core.data.sources import fetch_file

    if name not in CYCLES:
        raise ValueError(f"unknown cycle {name!r}; known: {', '.join(CYCLES)}")
    return read_cycle(fetch_file("cycles-epa", CYCLES[name]), name)


#: the WLTC class 3b cycle (UNECE GTR 15, the European WLTP test cycle, 1,800 s, 23.3 km) in the mirror: a file
#: of the same ``fastsim`` 2.1.5 wheel as the EPA cycles (``fastsim/resources/cycles/wltc_3b.csv``), not (yet) a
#: registered source, so it is read from ``$VEGA_MIRROR`` with its size and sha256 checked here
WLTC_MIRROR_PATH = "cycles/wltc_3b.csv"
WLTC_SIZE = 35006
WLTC_SHA256 = "a60c5cd56a226ae1561b5667e7c6a07aecb2d9d833e0ab59675d1ea559ea78ad"


def load_wltc(mirror: str | Path | None = None) -> Cycle:
    """The WLTC class 3b cycle from the mirror (``mirror``, else ``$VEGA_MIRROR``), size and sha256 checked.

    Raises
    ------
    FileNotFoundError
        when no mirror is given or the file is not in it; ValueError when the file is not the expected one.
    """
    import hashlib
    import os

    root = mirror or os.environ.get("VEGA_MIRROR")
    if not root:
        raise FileNotFoundError(f"the WLTC cycle is read from the data mirror: set VEGA_MIRROR (it holds "
                                f"{WLTC_MIRROR_PATH})")
    path = Path(root) / WLTC_MIRROR_PATH
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: VEGA_MIRROR={root} holds no WLTC cycle")
    data = path.read_bytes()
    if len(data) != WLTC_SIZE or hashlib.sha256(data).hexdigest() != WLTC_SHA256:
        raise ValueError(f"{path} is not the mirror's WLTC class 3b file (size {len(data)}, expected {WLTC_SIZE}; "
                         "sha256 differs)")
    return read_cycle(path, "wltc_3b")


@dataclass(frozen=True)
class CycleResult:
    """Energy of one vehicle over one cycle."""

    cycle: str
    distance_m: float
    duration_s: float
    battery_kwh: float
    """net energy out of the battery, kWh (traction / eta + aux - regenerated)"""
    traction_kwh: float
    """battery energy of the traction phases ([P_m]+ / eta), kWh"""
    regen_kwh: float
    """battery energy recovered by braking (mu [-P_m]+), kWh"""
    aux_kwh: float
    wall_kwh: float | None
    """battery energy / charger efficiency (None when the vehicle has none), kWh"""

    @property
    def battery_kwh_per_100mi(self) -> float:
        return 100.0 * self.battery_kwh / (self.distance_m / M_PER_MILE)

    @property
    def wall_kwh_per_100mi(self) -> float | None:
        return None if self.wall_kwh is None else 100.0 * self.wall_kwh / (self.distance_m / M_PER_MILE)


def simulate_cycle(vehicle: VehicleParams, cycle: Cycle, aux_w: float | None = None) -> CycleResult:
    """Drive ``cycle`` with ``vehicle`` (see the module docstring).

    Parameters
    ----------
    vehicle : VehicleParams
    cycle : Cycle
    aux_w : float, optional
        Auxiliary power, W, instead of ``vehicle.P_aux_w`` (the dyno tests: climate control off).
    """
    aux = float(vehicle.P_aux_w if aux_w is None else aux_w)
    if not (math.isfinite(aux) and aux >= 0):
        raise ValueError(f"auxiliary power must be a finite number of W >= 0, got {aux_w!r}")
    dt = np.diff(cycle.t_s)
    vbar = 0.5 * (cycle.v_ms[1:] + cycle.v_ms[:-1])
    acc = np.diff(cycle.v_ms) / dt
    sin_a = physics.sin_from_grade(0.5 * (cycle.grade[1:] + cycle.grade[:-1]))
    p_m = physics.mechanical_power_w(vbar, acc, vehicle.Cd, vehicle.Crr, vehicle.m_kg, vehicle.A_m2, sin_a)
    traction = float(np.sum(np.maximum(p_m, 0.0) / vehicle.eta * dt)) / J_PER_KWH
    regen = float(np.sum(vehicle.mu * np.maximum(-p_m, 0.0) * dt)) / J_PER_KWH
    aux_kwh = aux * float(np.sum(dt)) / J_PER_KWH
    battery = traction - regen + aux_kwh
    wall = None if vehicle.charger_efficiency is None else battery / vehicle.charger_efficiency
    return CycleResult(cycle.name, cycle.distance_m, cycle.duration_s, battery, traction, regen, aux_kwh, wall)


def validate(entries, aux_w: float | None = None, progress: bool = True) -> list[dict]:
    """UDDS and HWFET for every catalogue entry: one row per vehicle (kWh/100 mi, battery and wall).

    Parameters
    ----------
    entries : list of :class:`vega_core.vehicles.library.Entry`
    aux_w : float, optional
        Auxiliary load during the cycles, W (default :data:`vega_core.vehicles.rules.TEST_AUX_W`, the EPA test
        condition). Shipped presets without a charger efficiency get the rule's (FASTSim's 0.86) for the wall
        figure, marked in ``charger_efficiency_rule``.
    """
    from vega_core.vehicles import rules

    aux = rules.TEST_AUX_W if aux_w is None else float(aux_w)
    cycles = {n: load_cycle(n) for n in CYCLES}
    rows = []
    it = entries
    if progress:
        from rich.progress import track

        it = track(entries, description="EPA cycles", transient=True)
    for e in it:
        vp = e.vehicle
        rule_ce = vp.charger_efficiency is None
        if rule_ce:
            vp = vp.with_(charger_efficiency=rules.FASTSIM_CHARGER)
        res = {n: simulate_cycle(vp, c, aux) for n, c in cycles.items()}
        u, h = res["udds"], res["hwfet"]
        comb_bat = CITY_WEIGHT * u.battery_kwh_per_100mi + (1 - CITY_WEIGHT) * h.battery_kwh_per_100mi
        rows.append({
            "key": e.key, "name": e.name, "model_year": e.model_year, "drivetrain": e.drivetrain,
            "shipped": e.shipped, "m_kg": vp.m_kg, "CdA_m2": vp.Cd * vp.A_m2, "Crr": vp.Crr, "eta": vp.eta,
            "mu": vp.mu, "aux_w": aux, "charger_efficiency": vp.charger_efficiency,
            "charger_efficiency_rule": rule_ce,
            "udds_battery_kwh_per_100mi": u.battery_kwh_per_100mi, "udds_wall_kwh_per_100mi": u.wall_kwh_per_100mi,
            "hwfet_battery_kwh_per_100mi": h.battery_kwh_per_100mi, "hwfet_wall_kwh_per_100mi": h.wall_kwh_per_100mi,
            "combined_battery_kwh_per_100mi": comb_bat, "combined_wall_kwh_per_100mi": comb_bat / vp.charger_efficiency,
            "udds_regen_share": u.regen_kwh / u.traction_kwh if u.traction_kwh > 0 else 0.0,
            "udds_distance_mi": u.distance_m / M_PER_MILE, "hwfet_distance_mi": h.distance_m / M_PER_MILE,
        })
    return rows


def _stats(values) -> str:
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    return f"{v.min():.1f} / {np.median(v):.1f} / {v.max():.1f}" if v.size else "-"


def validation_markdown(rows: list[dict], lib: dict | None = None) -> str:
    """The ``benchmarks/results/vehicles.md`` report of :func:`validate` rows."""
    from vega_core.vehicles import rules

    lib_rows = [r for r in rows if not r["shipped"]]
    aux = rows[0]["aux_w"] if rows else rules.TEST_AUX_W
    out = ["# Vehicle library: EPA cycle energy per preset", "",
           "`vega vehicles validate --out benchmarks/results/vehicles.md`: every preset driven through the EPA "
           "UDDS (city) and HWFET (highway) dynamometer schedules with the physics model "
           "(`vega_core/vehicles/cycles.py`: 1 Hz steps at mean speed, eq. P_bat, flat road). Battery energy is the "
           "net energy out of the battery; wall energy is battery energy / charger efficiency (what an EPA test "
           f"measures at the plug). Auxiliary load {aux:g} W (climate control off, as in the EPA test; FASTSim's "
           "2022 Model 3 `auxKw`), not the presets' planning `P_aux`. Combined = 55 % city + 45 % highway. These "
           "are predictions from the coast-down curves and the drivetrain rules (`docs/vehicles.md`); no number "
           "was fitted to a published rating. The EPA's measured results for the same test vehicles are not in "
           "the mirror.", ""]
    if lib is not None:
        out += [f"Library build {lib.get('built_at', '')} (build version {lib.get('build_version')}): "
                f"{len(lib_rows)} presets.", ""]
    out += ["| kWh/100 mi (min / median / max over the library) | battery | wall |", "|---|---|---|"]
    for c, label in (("udds", "UDDS (city)"), ("hwfet", "HWFET (highway)"), ("combined", "combined")):
        out.append(f"| {label} | {_stats(r[f'{c}_battery_kwh_per_100mi'] for r in lib_rows)} | "
                   f"{_stats(r[f'{c}_wall_kwh_per_100mi'] for r in lib_rows)} |")
    out += ["", "| preset | year | drive | m (kg) | Cd·A (m²) | Crr | η | μ | UDDS bat | UDDS wall | HWFET bat | "
            "HWFET wall | comb. wall |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def f1(x):
        return "-" if x is None else f"{x:.1f}"

    for r in rows:
        mark = " (shipped; charger 0.86 by rule)" if r["charger_efficiency_rule"] else ""
        out.append(f"| `{r['key']}`{mark} | {r['model_year'] or '-'} | {r['drivetrain'] or '-'} | {r['m_kg']:.0f} | "
                   f"{r['CdA_m2']:.3f} | {r['Crr']:.4f} | {r['eta']:.3f} | {r['mu']:.3f} | "
                   f"{f1(r['udds_battery_kwh_per_100mi'])} | {f1(r['udds_wall_kwh_per_100mi'])} | "
                   f"{f1(r['hwfet_battery_kwh_per_100mi'])} | {f1(r['hwfet_wall_kwh_per_100mi'])} | "
                   f"{f1(r['combined_wall_kwh_per_100mi'])} |")
    return "\n".join(out) + "\n"
