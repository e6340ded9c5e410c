"""The European presets (and the BMW i3 60 Ah) on the WLTC class 3b cycle against their WLTP ratings (issue 27).

Every European preset of the vehicle library (``vega_core/vehicles/eu.py``: road load by one rule, no coast-down
curve) is driven through the WLTC class 3b cycle (``$VEGA_MIRROR/cycles/wltc_3b.csv``) with the project's own
cycle physics, :func:`vega_core.vehicles.cycles.simulate_cycle` (the one ``vega vehicles validate`` uses: 1 Hz
steps at mean speed, eq. P_bat, flat; auxiliary load 250 W, the dyno-test condition of
:data:`vega_core.vehicles.rules.TEST_AUX_W`). Its battery energy per km is compared with the consumption the
car's rating implies: open-ev-data's usable kWh / WLTP range of the same record (the preset's ``rating``).
Nothing is fitted: the rule's constants are medians of the EPA presets' coast-down fits.

Two reference rows, outside the median and worst error:

* the EPA twins: the same car's EPA-coast-down preset (Fiat 500e, Tesla Model 3 RWD / Long Range, Model Y Long
  Range AWD) over the same cycle against the same European rating: how far the physics and drivetrain rules
  alone are from WLTP, with a measured road load;
* the BMW i3 60 Ah (EPA MY 2015 coast-down): no WLTP rating in the mirror (the 60 Ah car predates WLTP), so its
  WLTC consumption is reported without an error.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_vehicles_wltc.py \
        [--out benchmarks/results/vehicles_wltc.json]

Prints the table; writes the JSON and its Markdown table beside it only with ``--out``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _results import write_json_md  # noqa: E402

from vega_core.vehicles import rules  # noqa: E402
from vega_core.vehicles.cycles import load_wltc, simulate_cycle  # noqa: E402
from vega_core.vehicles.library import catalog, load_library  # noqa: E402

#: European preset -> the EPA-coast-down preset of the same car (reference rows)
EPA_TWINS = {
    "fiat-500e-42-kwh-eu-2024": "fiat-500e-2024",
    "tesla-model-3-rwd-eu-2024": "tesla-model-3-rwd-2024",
    "tesla-model-3-long-range-awd-eu-2024": "tesla-model-3-long-range-awd-2024",
    "tesla-model-y-long-range-awd-eu-2024": "tesla-model-y-long-range-awd-2024",
}
I3_KEY = "bmw-i3-60-ah-2015"


def wh_per_km(vehicle, cycle) -> tuple[float, float]:
    """Battery and wall Wh/km of ``vehicle`` over ``cycle`` (test auxiliary load)."""
    r = simulate_cycle(vehicle, cycle, aux_w=rules.TEST_AUX_W)
    km = r.distance_m / 1000.0
    return 1000.0 * r.battery_kwh / km, (1000.0 * r.wall_kwh / km if r.wall_kwh is not None else float("nan"))


def run() -> dict:
    cycle = load_wltc()
    lib = load_library()
    by_key = {e.key: e for e in catalog()}
    records = {p["key"]: p for p in lib["presets"]}
    rows = []
    for key, p in records.items():
        if p.get("market") != "europe":
            continue
        e = by_key[key]
        v = e.vehicle
        bat, wall = wh_per_km(v, cycle)
        rated = 1000.0 * p["rating"]["battery_kwh"] / p["rating"]["range_km"]
        row = {"key": key, "name": e.name, "drivetrain": e.drivetrain, "m_kg": v.m_kg, "Crr": v.Crr, "Cd": v.Cd,
               "A_m2": v.A_m2, "CdA_m2": v.Cd * v.A_m2, "eta": v.eta, "mu": v.mu,
               "cd_rule": p["roadload_rule"]["cd_rule"], "wltp_range_km": p["rating"]["range_km"],
               "rating_battery_kwh": p["rating"]["battery_kwh"], "rating_src_file": p["rating"]["src_file"],
               "rated_wh_per_km": rated, "wltc_battery_wh_per_km": bat, "wltc_wall_wh_per_km": wall,
               "error_pct": 100.0 * (bat - rated) / rated}
        twin = EPA_TWINS.get(key)
        if twin:
            tb, _ = wh_per_km(by_key[twin].vehicle, cycle)
            tv = by_key[twin].vehicle
            row["epa_twin"] = {"key": twin, "m_kg": tv.m_kg, "Crr": tv.Crr, "CdA_m2": tv.Cd * tv.A_m2,
                               "wltc_battery_wh_per_km": tb, "error_pct": 100.0 * (tb - rated) / rated}
        rows.append(row)
    errs = [r["error_pct"] for r in rows]
    worst = max(rows, key=lambda r: abs(r["error_pct"]))
    i3 = by_key[I3_KEY].vehicle
    i3_bat, i3_wall = wh_per_km(i3, cycle)
    twins = [r["epa_twin"]["error_pct"] for r in rows if "epa_twin" in r]
    return {
        "cycle": {"name": cycle.name, "duration_s": cycle.duration_s, "distance_km": cycle.distance_m / 1000.0,
                  "file": "cycles/wltc_3b.csv"},
        "aux_w": rules.TEST_AUX_W, "rule": lib["rules"]["eu_roadload"], "build_version": lib["build_version"],
        "rows": rows,
        "summary": {"n": len(rows), "median_error_pct": statistics.median(errs),
                    "median_abs_error_pct": statistics.median(abs(x) for x in errs),
                    "mean_error_pct": statistics.fmean(errs),
                    "worst_error_pct": worst["error_pct"], "worst_key": worst["key"],
                    "within_10pct": sum(abs(x) <= 10 for x in errs),
                    "epa_twins_median_error_pct": statistics.median(twins) if twins else None},
        "bmw_i3": {"key": I3_KEY, "m_kg": i3.m_kg, "Crr": i3.Crr, "CdA_m2": i3.Cd * i3.A_m2,
                   "wltc_battery_wh_per_km": i3_bat, "wltc_wall_wh_per_km": i3_wall,
                   "rating": "none in the mirror (the 60 Ah i3 predates WLTP)"},
    }


def markdown(doc: dict) -> str:
    s, rule = doc["summary"], doc["rule"]
    out = ["# European presets on the WLTC class 3b cycle vs their WLTP ratings", "",
           "`benchmarks/bench_vehicles_wltc.py --out benchmarks/results/vehicles_wltc.json`: each European preset "
           "of the vehicle library (road load by the one rule of `docs/vehicles.md`, \"European presets\"; no "
           "coast-down) driven through the WLTC class 3b cycle "
           f"({doc['cycle']['duration_s']:.0f} s, {doc['cycle']['distance_km']:.2f} km, `{doc['cycle']['file']}` of "
           "the mirror) with the project's cycle physics (`vega_core/vehicles/cycles.py::simulate_cycle`, the one "
           f"`vega vehicles validate` uses; flat, auxiliary load {doc['aux_w']:g} W as in a dyno test). Rated = "
           "open-ev-data's usable kWh / WLTP range of the same record. Error = (simulated battery Wh/km - rated) / "
           "rated. Nothing was fitted to any rating: the rule's constants are medians of the EPA presets "
           f"(Crr {rule['crr']:g} of {rule['n_crr']} coast-down fits; effective Cd {rule['cd_default']:g} of "
           f"{rule['n_cd_default']}; effective / published Cd {rule['cd_published_factor']:g} of "
           f"{rule['n_cd_published_factor']}; m = curb + {rule['load_allowance_kg']:g} kg; "
           f"A = {rule['frontal_area_factor']:g} x width x height).", "",
           f"**{s['n']} cars: median error {s['median_error_pct']:+.1f} % (median |error| "
           f"{s['median_abs_error_pct']:.1f} %), worst {s['worst_error_pct']:+.1f} % (`{s['worst_key']}`), "
           f"{s['within_10pct']} of {s['n']} within ±10 %.**", "",
           "| preset | drive | m (kg) | Cd | A (m²) | Cd·A (m²) | WLTP km | usable kWh | rated Wh/km | WLTC Wh/km "
           "(battery) | error |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        out.append(f"| `{r['key']}` | {r['drivetrain']} | {r['m_kg']:.0f} | {r['Cd']:.3f} | {r['A_m2']:.3f} | "
                   f"{r['CdA_m2']:.3f} | {r['wltp_range_km']:.0f} | {r['rating_battery_kwh']:g} | "
                   f"{r['rated_wh_per_km']:.1f} | {r['wltc_battery_wh_per_km']:.1f} | {r['error_pct']:+.1f} % |")
    out += ["", "## Reference: the same cars with their EPA coast-down (not in the median)", "",
            "The EPA-tested twin of a European preset, over the same cycle and against the same European rating: "
            "what the physics and the drivetrain rules give with a measured road load (US versions: other wheels, "
            "mass and trim than the European car).", "",
            "| European preset | EPA twin | m (kg) EU / EPA | Crr EU / EPA | Cd·A EU / EPA | WLTC Wh/km EU / EPA | "
            "error EU / EPA |", "|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        t = r.get("epa_twin")
        if t:
            out.append(f"| `{r['key']}` | `{t['key']}` | {r['m_kg']:.0f} / {t['m_kg']:.0f} | {r['Crr']:.4f} / "
                       f"{t['Crr']:.4f} | {r['CdA_m2']:.3f} / {t['CdA_m2']:.3f} | {r['wltc_battery_wh_per_km']:.1f}"
                       f" / {t['wltc_battery_wh_per_km']:.1f} | {r['error_pct']:+.1f} % / {t['error_pct']:+.1f} % |")
    b = doc["bmw_i3"]
    out += ["", "## BMW i3 60 Ah (EPA MY 2015 coast-down)", "",
            f"`{b['key']}`: m {b['m_kg']:.0f} kg, Crr {b['Crr']:.4f}, Cd·A {b['CdA_m2']:.3f} m²: WLTC "
            f"{b['wltc_battery_wh_per_km']:.1f} Wh/km battery, {b['wltc_wall_wh_per_km']:.1f} Wh/km wall. Rating: "
            f"{b['rating']}; the real TUM drives of the mirror are the check for this car.", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write the JSON here and the Markdown table beside it (.md)")
    args = ap.parse_args(argv)
    doc = run()
    md = markdown(doc)
    print(md)
    if args.out:
        write_json_md(Path(args.out), doc, md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
