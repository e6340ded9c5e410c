"""``vega vehicles build``: the library of presets, built from the joined sources.

The built library ships with VEGA (``assets/vehicles/library.json``, read by :mod:`vega_core.vehicles.library`
through :func:`vega_core.paths.asset`): nothing here runs when a vehicle is listed, shown or resolved. This
module rebuilds it from the sources (``VEGA_MIRROR`` or their public origins) for ``vega vehicles build --out
FILE``; ``tests/test_vehicles_shipped.py`` checks that a rebuild from the mirror is byte for byte the shipped file.

For every resolved :class:`vega_core.vehicles.join.Decision`:

1. **Road load** (EPA rows of the configuration; identical repeats once, differing test vehicles averaged
   coefficient by coefficient, i.e. the mean coast-down curve): ``m_kg`` = equivalent test weight,
   ``Crr`` and ``Cd A`` from :func:`vega_core.vehicles.roadload.fit_roadload` (residual recorded). A configuration
   whose fit is implausible (:data:`~vega_core.vehicles.roadload.CDA_RANGE_M2`,
   :data:`~vega_core.vehicles.roadload.CRR_RANGE`: a data-entry error such as C x 10) is refused.
2. **Battery, DC maximum, charging curve** from one record: the chargeprice record when it has a measured curve
   (the curve is kW against the SoC of that record's battery, so all three come from it), else the open-ev-data
   record (battery and DC maximum; fields it lacks from the decision's ``fallback`` record), else the chargeprice
   record with its default curve. Without a measured curve the curve is :func:`generic_curve_shape` scaled to
   the DC maximum.
3. **Frontal area and Cd**: ``A = 0.80 W H`` from open-ev-data's width and height
   (:func:`vega_core.vehicles.rules.frontal_area_m2`), ``Cd = (Cd A) / A``: the product the physics uses stays the
   coast-down's. With no dimensions, ``A = (Cd A) / Cd`` when open-ev-data publishes Cd, else the median ``A``
   of the library's presets of the same EPA vehicle type (car / truck).
4. ``eta``, ``mu``, ``P_aux_w``, ``charger_efficiency``: the drivetrain rule (:mod:`vega_core.vehicles.rules`).
5. ``connectors``: the North American plugs (:func:`vega_core.vehicles.connectors.library_connectors`): the DC
   plug family of the joined chargeprice record (``dc_charger.ports``), else the rule; Tesla NACS; AC Type 1.

Then the European presets (:mod:`vega_core.vehicles.eu`: open-ev-data records without an EPA curve, road load by
one rule whose medians come from the EPA presets above), appended after them.

Every preset lists its sources row by row (file, row id, fields taken); ``inputs`` records the size and sha256
of each source file. :func:`library_text` is the shipped file's one serialisation (the build's time and
duration left out, one record a line), so a rebuild of unchanged inputs gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import time
from pathlib import Path

import numpy as np

from vega_core.energy.physics import VehicleParams
from vega_core.io import atomic_write_text, strict_json
from vega_core.vehicles import rules
from vega_core.vehicles.connectors import library_connectors
from vega_core.vehicles.eu import build_eu_presets
from vega_core.vehicles.join import JoinReport, Resolved, join_all
from vega_core.vehicles.roadload import LB_KG, V_FIT_HI_MS, V_FIT_LO_MS, fit_roadload
from vega_core.vehicles.sources import (
    CP_FILE,
    CP_SOURCE,
    EPA_FILE,
    EPA_SOURCE,
    OED_FILE,
    OED_SOURCE,
    CpRow,
    OedRow,
    Sources,
    load_sources,
)

#: bump when the built presets change for the same inputs (then rebuild the shipped library with --out)
BUILD_VERSION = 3  # 3: the BMW i3 60 Ah and the European presets (issue 27)
#: keys of :func:`build_library`'s result that describe the run, not the vehicles (not in the shipped file)
RUN_KEYS = ("built_at", "build_s")
#: top-level lists of the library written one record a line (:func:`library_text`)
_LINE_LISTS = ("presets", "refused", "left_out")


# ---------------------------------------------------------------------------- curves
def generic_curve_shape(cp_rows: list[CpRow]) -> dict:
    """The generic DC charging curve shape: the median, SoC point by SoC point, of chargeprice's *measured* curves
    (battery-electric, DC maximum >= :data:`~vega_core.vehicles.rules.GENERIC_CURVE_MIN_KW`, each distinct curve
    once), each normalised by its own peak. Returns ``{"soc_pct": [...], "fraction": [...], "n_curves": N,
    "ids": [...]}``; a car's curve is ``fraction * dc_max_kw``."""
    seen, shapes, ids = set(), [], []
    soc = np.asarray(rules.GENERIC_CURVE_SOC)
    for r in cp_rows:
        if not (r.measured_curve and r.kind == "bev" and (r.dc_max_kw or 0) >= rules.GENERIC_CURVE_MIN_KW):
            continue
        if r.curve in seen:
            continue
        seen.add(r.curve)
        pts = rules.clean_curve(r.curve)
        p = np.interp(soc, [s for s, _ in pts], [k for _, k in pts])
        shapes.append(p / p.max())
        ids.append(r.id)
    if not shapes:
        raise ValueError("no measured chargeprice curve to build the generic curve shape from")
    frac = np.median(np.array(shapes), axis=0)
    return {"soc_pct": [float(s) for s in soc], "fraction": [round(float(f), 4) for f in frac],
            "n_curves": len(shapes), "ids": ids}


# ---------------------------------------------------------------------------- one preset
class Refused(ValueError):
    """A resolved decision that still cannot make a preset (the message says why)."""


def _src(source: str, file: str, row, key: str, fields: list[str]) -> dict:
    return {"source": source, "file": file, "row": row, "key": key, "fields": fields}


def _oed_key(r: OedRow) -> str:
    t = f" trim {r.trim}" if r.trim else ""
    return f"{r.make} {r.model} {r.year or ''} {r.variant}{t}".replace("  ", " ").strip()


def _first(rows: list[OedRow | None], attr: str) -> tuple[float | None, OedRow | None]:
    for r in rows:
        if r is not None and getattr(r, attr) is not None:
            return getattr(r, attr), r
    return None, None


def build_preset(res: Resolved, generic: dict) -> dict:
    """The library entry of one resolved decision (see the module docstring); :class:`Refused` when the data
    cannot make a complete preset."""
    d = res.decision
    rows = list({(r.a_lbf, r.b_lbf_mph, r.c_lbf_mph2, r.etw_lb): r for r in res.epa}.values())  # repeats once
    a = float(np.mean([r.a_lbf for r in rows]))
    b = float(np.mean([r.b_lbf_mph for r in rows]))
    c = float(np.mean([r.c_lbf_mph2 for r in rows]))
    m_kg = rows[0].etw_lb * LB_KG
    fit = fit_roadload(a, b, c, m_kg)
    if not fit.plausible:
        raise Refused(f"implausible coast-down fit (Cd A {fit.CdA_m2:.2f} m^2, Crr {fit.Crr:.4f}) from A={a:g} "
                      f"B={b:g} C={c:g}: a data-entry error in the EPA row")
    drivetrain = d.drivetrain or rules.drivetrain_class(rows[0].drive)
    rule = rules.DRIVETRAIN_RULES[drivetrain]
    sources = [_src(EPA_SOURCE, EPA_FILE, r.line, f"{r.model_year} {r.make} {r.model} ({r.drive}, ETW {r.etw_lb:g} "
                    f"lb, test vehicle {r.test_vehicle_id}, {r.source_file})",
                    ["m_kg (ETW)", "Crr", "Cd*A (A, B, C)"] + ([] if d.drivetrain else ["drivetrain"]))
               for r in sorted(res.epa, key=lambda r: r.line)]
    oed_rows = [res.oed, res.fallback]
    cp = res.cp
    if cp is not None and cp.measured_curve:
        if cp.usable_kwh is None or cp.dc_max_kw is None:
            raise Refused(f"chargeprice record {cp.id} has a curve but no battery or DC maximum")
        battery, dc_max, curve = cp.usable_kwh, cp.dc_max_kw, rules.clean_curve(cp.curve)
        kind = "measured"
        sources.append(_src(CP_SOURCE, CP_FILE, cp.id, f"{cp.brand} {cp.model} {cp.variant} ({cp.release_year})",
                            ["battery_kwh", "dc_max_kw", "charge_curve"]))
    else:
        battery, b_row = _first(oed_rows, "batt_net_kwh")
        dc_max, d_row = _first(oed_rows, "dc_max_kw")
        taken: dict[str, list[str]] = {}
        if battery is not None and dc_max is not None:
            taken.setdefault(b_row.src_file, []).append("battery_kwh")
            taken.setdefault(d_row.src_file, []).append("dc_max_kw")
            for r in (res.oed, res.fallback):
                if r is not None and r.src_file in taken:
                    sources.append(_src(OED_SOURCE, OED_FILE, r.src_file, _oed_key(r), taken.pop(r.src_file)))
        elif cp is not None and cp.usable_kwh is not None and cp.dc_max_kw is not None:
            battery, dc_max = cp.usable_kwh, cp.dc_max_kw
            sources.append(_src(CP_SOURCE, CP_FILE, cp.id, f"{cp.brand} {cp.model} {cp.variant} ({cp.release_year}, "
                                "chargeprice default curve not used)", ["battery_kwh", "dc_max_kw"]))
        else:
            raise Refused("no battery capacity and DC maximum in the joined records")
        curve = tuple((s, round(f * dc_max, 2)) for s, f in zip(generic["soc_pct"], generic["fraction"], strict=True))
        kind = "generic"
        sources.append({"rule": "generic curve shape", "fields": ["charge_curve"],
                        "key": f"median of {generic['n_curves']} measured chargeprice curves x dc_max_kw"})
    # frontal area: the first record with width and height among oed, dims, fallback
    dim_rows = [res.oed, res.dims, res.fallback]
    dim_row = next((r for r in dim_rows if r is not None and r.width_mm and r.height_mm), None)
    cd_pub, cd_row = _first(dim_rows, "drag_cd")
    if dim_row is not None:
        area, area_rule = rules.frontal_area_m2(dim_row.width_mm, dim_row.height_mm), \
            f"{rules.FRONTAL_AREA_FACTOR} x width x height"
        sources.append(_src(OED_SOURCE, OED_FILE, dim_row.src_file, _oed_key(dim_row), ["A_m2 (width, height)"]))
    elif cd_pub is not None:
        area, area_rule = fit.CdA_m2 / cd_pub, "Cd A / published Cd"
        sources.append(_src(OED_SOURCE, OED_FILE, cd_row.src_file, _oed_key(cd_row), ["A_m2 (published Cd)"]))
    else:
        area, area_rule = None, "median of the same vehicle type"  # filled in by build_library
    if cd_row is not None and not any(s.get("row") == cd_row.src_file for s in sources):
        sources.append(_src(OED_SOURCE, OED_FILE, cd_row.src_file, _oed_key(cd_row), ["cd_published (check only)"]))
    sources.append({"rule": f"drivetrain {drivetrain}", "fields": ["eta", "mu", "P_aux_w", "charger_efficiency"],
                    "key": rule.basis})
    plugs, plug_sources = library_connectors(d.make, d.model, cp.id if cp else None, cp.dc_ports if cp else ())
    sources += plug_sources
    params = {"eta": rule.eta, "mu": rule.mu, "P_aux_w": rule.P_aux_w, "battery_kwh": float(battery),
              "dc_max_kw": float(dc_max), "charge_curve": [list(p) for p in curve],
              "charger_efficiency": rule.charger_efficiency, "Crr": fit.Crr, "m_kg": round(m_kg, 1),
              "name": d.name, "connectors": list(plugs)}
    return {
        "key": d.key, "name": d.name, "make": d.make, "model": d.model, "variant": d.variant, "model_year": d.year,
        "drivetrain": drivetrain, "vehicle_type": rows[0].vehicle_type, "default": d.default, "note": d.note,
        "CdA_m2": fit.CdA_m2, "A_m2": area, "area_rule": area_rule,
        "cd_published": cd_pub, "params": params, "charge_curve_kind": kind,
        "fit": {"epa_abc": [a, b, c], "f0_n": fit.f0_n, "f1_n_per_ms": fit.f1_n_per_ms, "f2_n_per_ms2": fit.f2_n_per_ms2,
                "v_range_kmh": [V_FIT_LO_MS * 3.6, V_FIT_HI_MS * 3.6], "rms_residual_n": fit.rms_residual_n,
                "max_residual_n": fit.max_residual_n, "rel_rms_residual": fit.rel_rms_residual,
                "n_rows": len(res.epa), "n_curves_averaged": len(rows)},
        "sources": sources,
    }


def _finish(entry: dict) -> dict:
    """Set ``A_m2`` / ``Cd`` and validate the vehicle through :class:`VehicleParams`."""
    p = dict(entry["params"])
    p["A_m2"] = entry["A_m2"]
    p["Cd"] = entry["CdA_m2"] / entry["A_m2"]
    vp = VehicleParams.from_dict(p)  # the same checks as any vehicle file
    entry["vehicle"] = vp.to_dict()
    del entry["params"]
    return entry


def build_library(src: Sources | None = None) -> dict:
    """Join, fit and assemble every preset from the sources (:func:`~vega_core.vehicles.sources.load_sources`:
    ``VEGA_MIRROR`` or download); returns the library dict (nothing written; see :func:`write_library`).

    Raises
    ------
    vega_core.data.sources.SourceError
        when an input is not in ``VEGA_MIRROR`` and cannot be fetched.
    """
    t0 = time.perf_counter()
    src = src or load_sources()
    rep: JoinReport = join_all(src)
    generic = generic_curve_shape(src.cp)
    presets, refused = [], [{"key": d.key, "name": d.name, "reason": msg} for d, msg in rep.refused]
    for res in rep.resolved:
        try:
            presets.append(build_preset(res, generic))
        except Refused as exc:
            refused.append({"key": res.decision.key, "name": res.decision.name, "reason": str(exc)})
    by_type: dict[str, list[float]] = {}
    for e in presets:
        if e["A_m2"] is not None:
            by_type.setdefault(e["vehicle_type"], []).append(e["A_m2"])
    all_a = [a for v in by_type.values() for a in v]
    for e in presets:
        if e["A_m2"] is None:
            e["A_m2"] = round(statistics.median(by_type.get(e["vehicle_type"]) or all_a), 4)
            e["area_rule"] += f" ({e['vehicle_type']})"
            e["sources"].append({"rule": "frontal area", "fields": ["A_m2"],
                                 "key": f"median A of the library's {e['vehicle_type']} presets with dimensions"})
    eu, eu_refused, eu_rule = build_eu_presets(src, presets, generic)  # the rule from the EPA presets only
    presets = [_finish(e) for e in presets + eu]
    refused += eu_refused
    keys = [e["key"] for e in presets]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ValueError(f"duplicate preset keys {dup}: give the decisions distinct variants")
    return {
        "build_version": BUILD_VERSION, "built_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "build_s": round(time.perf_counter() - t0, 3), "inputs": src.identity,
        "rules": {"drivetrain": {k: dataclasses.asdict(v) for k, v in rules.DRIVETRAIN_RULES.items()},
                  "frontal_area_factor": rules.FRONTAL_AREA_FACTOR, "test_aux_w": rules.TEST_AUX_W,
                  "fit_speed_range_kmh": [V_FIT_LO_MS * 3.6, V_FIT_HI_MS * 3.6], "eu_roadload": eu_rule},
        "generic_curve": generic, "presets": presets, "refused": refused,
        "left_out": [dataclasses.asdict(x) for x in rep.left_out],
    }


def shipped_form(lib: dict) -> dict:
    """``lib`` as the shipped file holds it: without :data:`RUN_KEYS`, JSON types only (lists, not tuples)."""
    return json.loads(library_text(lib))


def library_text(lib: dict) -> str:
    """The shipped serialisation of a library: compact strict JSON (ASCII), :data:`RUN_KEYS` left out, one
    top-level key a line and one record of ``presets`` / ``refused`` / ``left_out`` a line (readable diffs)."""
    def one(x) -> str:
        return strict_json(x, indent=None, separators=(",", ":"))

    lines = []
    items = [(k, v) for k, v in lib.items() if k not in RUN_KEYS]
    for i, (k, v) in enumerate(items):
        end = "," if i < len(items) - 1 else ""
        if k in _LINE_LISTS and isinstance(v, list) and v:
            lines.append(f"{one(k)}:[")
            lines += [one(x) + ("," if j < len(v) - 1 else "") for j, x in enumerate(v)]
            lines.append("]" + end)
        else:
            lines.append(f"{one(k)}:{one(v)}{end}")
    return "{\n" + "\n".join(lines) + "\n}\n"


def write_library(lib: dict, out: str | Path) -> Path:
    """Write :func:`library_text` of ``lib`` to ``out`` atomically (folders created); returns the path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, library_text(lib))
    return out
