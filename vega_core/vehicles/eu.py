"""European-market presets (issue 27, item 6): cars French drivers have, which have no EPA coast-down curve.

Every other library preset starts from an EPA road-load row (:mod:`vega_core.vehicles.join`). The cars here are
not sold in the US (Renault, Peugeot, Dacia, Skoda, MG) or are the European versions of cars that are (Tesla
Model 3 / Y, Fiat 500e), so their road load comes from **one rule** (:func:`roadload_rule`, ``docs/vehicles.md``,
"European presets"), applied to every one of them the same way and tuned to no rating:

* mass ``m = curb_kg + 300 lb`` (open-ev-data's curb mass plus the EPA's load allowance, the same rule that makes
  the EPA's equivalent test weight, so ``m_kg`` means what it means for every other preset);
* ``Crr`` = the median ``Crr`` of the library's coast-down fits (the EPA presets);
* ``A = 0.80 x width x height`` (:func:`vega_core.vehicles.rules.frontal_area_m2`, the library's frontal-area rule);
* ``Cd`` = open-ev-data's published (wind-tunnel) Cd times the median ratio of the effective (coast-down) Cd to the
  published Cd over the EPA presets that have both; without a published Cd, the median effective Cd of the EPA
  presets with dimensions;
* ``eta``, ``mu``, ``P_aux_w``, charger: the drivetrain rule (:data:`vega_core.vehicles.rules.DRIVETRAIN_RULES`).

The medians are computed at build time from the EPA presets of the same build (nothing is typed in), recorded in
the library (``rules.eu_roadload``) and in each preset's ``sources``. Battery, DC maximum and curve follow the
library's rule: a measured chargeprice curve brings its own battery and DC maximum; otherwise open-ev-data's usable
kWh and DC maximum with the generic curve shape. Plugs: CCS2 + Type 2 (AC), the European market's. Each preset
keeps the rating it is validated against (``rating``: open-ev-data's WLTP range and usable kWh of the same record;
``benchmarks/bench_vehicles_wltc.py``).
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass

from vega_core.vehicles import rules
from vega_core.vehicles.connectors import CCS2, CONNECTORS, TYPE2
from vega_core.vehicles.join import CpQuery, JoinError, OedQuery, slug
from vega_core.vehicles.roadload import LB_KG
from vega_core.vehicles.sources import CP_FILE, CP_SOURCE, OED_FILE, OED_SOURCE, CpRow, OedRow, Sources

#: the load allowance added to the curb mass, lb (the EPA's equivalent test weight = curb + 300 lb)
LOAD_ALLOWANCE_LB = 300.0
LOAD_ALLOWANCE_KG = LOAD_ALLOWANCE_LB * LB_KG
#: the EPA vehicle type the European presets are filed under (all are passenger cars)
VEHICLE_TYPE = "Car"


@dataclass(frozen=True)
class EuDecision:
    """One reviewed European preset: an open-ev-data record (and optionally a chargeprice record with a measured
    curve of the same car), the drivetrain, and a second open-ev-data record for fields the first lacks."""

    make: str
    model: str
    variant: str
    year: int
    oed: OedQuery
    drivetrain: str
    cp: CpQuery | None = None
    fallback: OedQuery | None = None
    """an open-ev-data record for fields ``oed`` lacks (curb mass, DC maximum), recorded per field"""
    note: str = ""
    default: bool = True
    """the preset a bare model name resolves to; False where an EPA preset of the model is already the default
    (Tesla Model 3 / Y, Fiat 500e: those names keep resolving as before)"""

    @property
    def name(self) -> str:
        return f"{self.make} {self.model} {self.variant} (EU, {self.year})".replace("  ", " ")

    @property
    def key(self) -> str:
        return slug(f"{self.make} {self.model} {self.variant} eu {self.year}")


_O, _C = OedQuery, CpQuery
_CP_CURVE = "chargeprice's measured curve of the 2020 car (same battery and charger): battery, DC maximum and curve"

#: the European presets, in library order (appended after the EPA presets)
EU_DECISIONS: tuple[EuDecision, ...] = (
    EuDecision("Renault", "Megane E-Tech", "EV60", 2024, _O("Renault", "Megane E-Tech Electric", 2024, "", "Base"),
               "FWD", note="EV60 = the 60 kWh (57 usable) Megane E-Tech Electric, the base open-ev-data record"),
    EuDecision("Renault", "5 E-Tech", "52 kWh", 2024, _O("Renault", "5 E-Tech", 2024, "", "Base"), "FWD",
               note="the 52 kWh (50 usable) Renault 5 E-Tech, the base open-ev-data record"),
    EuDecision("Peugeot", "e-208", "50 kWh", 2023, _O("Peugeot", "e-208", 2023, ""), "FWD",
               cp=_C("Peugeot", "e-208", "11 kW-AC", 2020),
               note="the 2020-2023 e-208 (50 kWh gross); " + _CP_CURVE, default=False),
    EuDecision("Peugeot", "e-208", "51 kWh", 2024, _O("Peugeot", "e-208", 2024, ""), "FWD",
               note="the 2024 e-208 with the 51 kWh battery (open-ev-data: 50 usable, 54 gross)"),
    EuDecision("Peugeot", "e-2008", "50 kWh", 2023, _O("Peugeot", "e-2008", 2023, ""), "FWD",
               cp=_C("Peugeot", "e-2008", "11 kW-AC", 2020),
               note="the 2020-2023 e-2008 (50 kWh gross); " + _CP_CURVE, default=False),
    EuDecision("Peugeot", "e-2008", "51 kWh", 2024, _O("Peugeot", "e-2008", 2024, ""), "FWD",
               note="the 2024 e-2008 with the 51 kWh battery (open-ev-data: 50 usable, 54 gross)"),
    EuDecision("Fiat", "500e", "42 kWh", 2024, _O("Fiat", "500e", 2024, ""), "FWD",
               note="the 42 kWh (37.3 usable) 500e, European version of the EPA-tested 500e 2024 (the model's "
                    "default); chargeprice gives only its default curve for it (not used)", default=False),
    EuDecision("Dacia", "Spring", "26.8 kWh", 2024, _O("Dacia", "Spring", 2024, ""), "FWD",
               note="the 26.8 kWh Spring (Essential); chargeprice gives only its default curve (not used)"),
    EuDecision("Volkswagen", "ID.3", "Pro 58 kWh", 2024, _O("Volkswagen", "ID.3", 2024, ""), "RWD",
               note="the ID.3 Pro (58 kWh usable, 135 kW), the base open-ev-data record; chargeprice's 58 kWh "
                    "curve is the 2020 car's 100 kW charger (not used)"),
    EuDecision("Skoda", "Enyaq", "80", 2024, _O("Škoda", "Enyaq iV", 2024, ""), "RWD",
               fallback=_O("Volkswagen", "ID.4", 2024, ""),
               note="the Enyaq iV 80 (77 kWh usable); open-ev-data gives no curb mass for any Enyaq: the curb mass "
                    "of the VW ID.4 Pro 2024 record (the same MEB platform, 77 kWh battery and rear motor)"),
    EuDecision("MG", "MG4", "Long Range 64 kWh", 2024,
               _O("MG Motor", "MG4", None, "Long Range", src_file="src/mg/mg4/2024/mg4_long_range.json"), "RWD",
               fallback=_O("MG Motor", "MG4", 2024, ""),
               note="the 64 kWh (61 usable) MG4 Long Range; its record gives no DC maximum: the base 2024 MG4 "
                    "record's"),
    EuDecision("Tesla", "Model 3", "RWD", 2024, _O("Tesla", "Model 3", 2024, "", "Rear-Wheel Drive"), "RWD",
               note="the European Model 3 (Highland) RWD, WLTP range of open-ev-data", default=False),
    EuDecision("Tesla", "Model 3", "Long Range AWD", 2024, _O("Tesla", "Model 3", 2024, "Long Range"), "AWD",
               note="the European Model 3 (Highland) Long Range AWD", default=False),
    EuDecision("Tesla", "Model Y", "Long Range RWD", 2024, _O("Tesla", "Model Y", 2024, "", "Long Range RWD"),
               "RWD", note="the European Model Y Long Range RWD", default=False),
    EuDecision("Tesla", "Model Y", "Long Range AWD", 2024, _O("Tesla", "Model Y", 2024, "Long Range AWD"), "AWD",
               note="the European Model Y Long Range AWD (open-ev-data's WLTP range taken as published)",
               default=False),
)

#: cars of the issue's list that are not built, and why (``docs/vehicles.md``)
EU_NOT_BUILT: tuple[tuple[str, str], ...] = (
    ("Renault Zoe (R135 ZE50)", "no open-ev-data record (no curb mass, dimensions or WLTP range in the mirror); "
                                "chargeprice has its battery (52 kWh), DC maximum (46 kW) and a measured curve "
                                "(record 5079c683-69ba-44b3-b8c8-d31fa00c97a1)"),
    ("Skoda Enyaq 85", "no open-ev-data record of the 85 (the Enyaq iV 80 is built)"),
)


# ---------------------------------------------------------------------------- the road-load rule
def roadload_rule(epa_presets: list[dict]) -> dict:
    """The rule's constants from the library's EPA presets (entries of :func:`vega_core.vehicles.build.build_preset`
    after ``A_m2`` is set): ``crr`` (median Crr of the coast-down fits), ``cd_default`` (median ``Cd A / A`` of
    the presets whose ``A`` comes from width x height), ``cd_published_factor`` (median of that effective Cd over
    open-ev-data's published Cd, presets with both), each with the number of presets it is the median of."""
    crr = [e["params"]["Crr"] if "params" in e else e["vehicle"]["Crr"] for e in epa_presets]
    dims = [e for e in epa_presets if e["area_rule"].startswith(f"{rules.FRONTAL_AREA_FACTOR} x")]
    cd_eff = [e["CdA_m2"] / e["A_m2"] for e in dims]
    ratio = [e["CdA_m2"] / e["A_m2"] / e["cd_published"] for e in dims if e.get("cd_published")]
    if not (crr and cd_eff and ratio):
        raise ValueError("the European road-load rule needs EPA presets with dimensions and a published Cd")
    return {"crr": round(statistics.median(crr), 6), "n_crr": len(crr),
            "cd_default": round(statistics.median(cd_eff), 4), "n_cd_default": len(cd_eff),
            "cd_published_factor": round(statistics.median(ratio), 4), "n_cd_published_factor": len(ratio),
            "load_allowance_kg": round(LOAD_ALLOWANCE_KG, 2), "frontal_area_factor": rules.FRONTAL_AREA_FACTOR}


def apply_rule(rule: dict, curb_kg: float, width_mm: float, height_mm: float, cd_published: float | None) -> dict:
    """The road-load terms of one car by the rule: ``m_kg``, ``Crr``, ``A_m2``, ``Cd``, ``CdA_m2`` and how Cd was
    chosen (``cd_rule``). The same function for every European preset (and for the test that recomputes one)."""
    area = rules.frontal_area_m2(width_mm, height_mm)
    if cd_published:
        cd, how = cd_published * rule["cd_published_factor"], (
            f"published Cd {cd_published:g} x {rule['cd_published_factor']:g} (median effective / published Cd, "
            f"{rule['n_cd_published_factor']} EPA presets)")
    else:
        cd, how = rule["cd_default"], (f"no published Cd: median effective Cd {rule['cd_default']:g} of "
                                       f"{rule['n_cd_default']} EPA presets")
    return {"m_kg": round(curb_kg + rule["load_allowance_kg"], 1), "Crr": rule["crr"], "A_m2": round(area, 4),
            "Cd": round(cd, 4), "CdA_m2": round(cd, 4) * round(area, 4), "cd_rule": how}


# ---------------------------------------------------------------------------- presets
def _oed_key(r: OedRow) -> str:
    t = f" trim {r.trim}" if r.trim else ""
    return f"{r.make} {r.model} {r.year or ''} {r.variant}{t}".replace("  ", " ").strip()


def _field(rows: list[OedRow | None], attr: str):
    for r in rows:
        if r is not None and getattr(r, attr) is not None:
            return getattr(r, attr), r
    return None, None


def build_eu_preset(d: EuDecision, src: Sources, rule: dict, generic: dict) -> dict:
    """The library entry of one European decision (``vehicle`` still to be made by ``build._finish``);
    :class:`vega_core.vehicles.join.JoinError` when a record is missing or ambiguous, ValueError when a field the
    rule needs is in neither record."""
    oed = d.oed.match(src.oed)
    fb = d.fallback.match(src.oed) if d.fallback else None
    cp: CpRow | None = d.cp.match(src.cp) if d.cp else None
    rows = [oed, fb]
    taken: dict[str, list[str]] = {}

    def need(attr: str, field: str):
        v, r = _field(rows, attr)
        if v is None:
            raise ValueError(f"{d.name}: no {attr} in {d.oed.describe()}" + (f" or {d.fallback.describe()}" if fb
                                                                            else ""))
        taken.setdefault(r.src_file, []).append(field)
        return v

    curb, width, height = need("curb_kg", "m_kg (curb + 300 lb)"), need("width_mm", "A_m2 (width)"), \
        need("height_mm", "A_m2 (height)")
    cd_pub, cd_row = _field([oed], "drag_cd")
    if cd_row is not None:
        taken.setdefault(cd_row.src_file, []).append("Cd (published)")
    if oed.wltp_range_km is None or oed.batt_net_kwh is None:
        raise ValueError(f"{d.name}: {d.oed.describe()} gives no WLTP range or usable kWh to validate against")
    sources = []
    if cp is not None and cp.measured_curve and cp.usable_kwh is not None and cp.dc_max_kw is not None:
        battery, dc_max, curve, kind = cp.usable_kwh, cp.dc_max_kw, rules.clean_curve(cp.curve), "measured"
        sources.append({"source": CP_SOURCE, "file": CP_FILE, "row": cp.id,
                        "key": f"{cp.brand} {cp.model} {cp.variant} ({cp.release_year})",
                        "fields": ["battery_kwh", "dc_max_kw", "charge_curve"]})
    elif cp is not None:
        raise ValueError(f"{d.name}: chargeprice record {cp.id} has no measured curve with battery and DC maximum")
    else:
        battery, dc_max = need("batt_net_kwh", "battery_kwh"), need("dc_max_kw", "dc_max_kw")
        curve = tuple((s, round(f * dc_max, 2)) for s, f in zip(generic["soc_pct"], generic["fraction"], strict=True))
        kind = "generic"
    taken.setdefault(oed.src_file, []).append("rating (wltp_range_km, batt_net_kwh)")
    for r in (oed, fb):
        if r is not None and r.src_file in taken:
            sources.append({"source": OED_SOURCE, "file": OED_FILE, "row": r.src_file, "key": _oed_key(r),
                            "fields": taken.pop(r.src_file)})
    if kind == "generic":
        sources.append({"rule": "generic curve shape", "fields": ["charge_curve"],
                        "key": f"median of {generic['n_curves']} measured chargeprice curves x dc_max_kw"})
    rl = apply_rule(rule, curb, width, height, cd_pub)
    sources.append({"rule": "road load (European preset, no coast-down)", "fields": ["m_kg", "Crr", "A_m2", "Cd"],
                    "key": (f"m = curb + {LOAD_ALLOWANCE_LB:g} lb; Crr = median {rule['crr']:g} of {rule['n_crr']} "
                            f"EPA coast-down fits; A = {rules.FRONTAL_AREA_FACTOR} x width x height; Cd: "
                            f"{rl['cd_rule']}")})
    dt = rules.DRIVETRAIN_RULES[d.drivetrain]
    sources.append({"rule": f"drivetrain {d.drivetrain}", "fields": ["eta", "mu", "P_aux_w", "charger_efficiency"],
                    "key": dt.basis})
    plugs = (CCS2, TYPE2)
    if cp is not None:
        sources.append({"source": CP_SOURCE, "file": CP_FILE, "row": cp.id, "key": f"dc_charger.ports "
                        f"{list(cp.dc_ports)}, ac_charger.ports {list(cp.ac_ports)}",
                        "fields": ["connectors (European version: ccs -> CCS2, type2)"]})
    sources.append({"rule": "connectors: European market", "fields": ["connectors"],
                    "key": "CCS2 (DC) and Type 2 (AC, IEC 62196-2), the European market's inlets"})
    params = {"eta": dt.eta, "mu": dt.mu, "P_aux_w": dt.P_aux_w, "battery_kwh": float(battery),
              "dc_max_kw": float(dc_max), "charge_curve": [list(p) for p in curve],
              "charger_efficiency": dt.charger_efficiency, "Crr": rl["Crr"], "m_kg": rl["m_kg"], "name": d.name,
              "connectors": [c for c in CONNECTORS if c in plugs]}
    return {
        "key": d.key, "name": d.name, "make": d.make, "model": d.model, "variant": d.variant, "model_year": d.year,
        "drivetrain": d.drivetrain, "vehicle_type": VEHICLE_TYPE, "default": d.default, "note": d.note,
        "CdA_m2": rl["CdA_m2"], "A_m2": rl["A_m2"], "area_rule": f"{rules.FRONTAL_AREA_FACTOR} x width x height",
        "cd_published": cd_pub, "params": params, "charge_curve_kind": kind, "market": "europe",
        "roadload_rule": {"curb_kg": curb, "width_mm": width, "height_mm": height, "cd_rule": rl["cd_rule"]},
        "rating": {"cycle": "WLTP", "range_km": oed.wltp_range_km, "battery_kwh": oed.batt_net_kwh,
                   "src_file": oed.src_file},
        "sources": sources,
    }


def build_eu_presets(src: Sources, epa_presets: list[dict], generic: dict) -> tuple[list[dict], list[dict], dict]:
    """``(presets, refused, rule)``: every :data:`EU_DECISIONS` preset (a decision whose records do not resolve
    is refused with the reason), by the rule of the EPA presets ``epa_presets``."""
    rule = roadload_rule(epa_presets)
    out, refused = [], []
    for d in EU_DECISIONS:
        try:
            out.append(build_eu_preset(d, src, rule, generic))
        except (JoinError, ValueError) as exc:
            refused.append({"key": d.key, "name": d.name, "reason": str(exc)})
    return out, refused, rule
