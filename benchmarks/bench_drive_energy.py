"""``vega energy`` on the real BMW i3 drives of the mirror (issue 27, item 7): the energy the model gives each
logged drive against the battery energy the car measured, nothing fitted to them.

For every trip of ``driving/bmw_i3`` (47: TripA = summer, TripB = winter; each at its own logged ambient
temperature): ``energy_kwh`` (the trace, sample by sample), ``segments_kwh`` (the drive cut into ~1 km pieces at
their mean speed, as the planner prices edges) and ``measured_kwh`` (``-V x I`` integrated), from
:func:`vega_core.drives.energy.drive_energy`. Reports per trip and, overall / summer / winter, the median
and worst |error| of each against the measured energy, and the median signed error.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_drive_energy.py --vehicle "bmw i3 60 ah" \\
        --out benchmarks/results/drive_energy_bmw.json

Without ``--out`` the JSON and Markdown go to ``$VEGA_CACHE/runs/bench_drive_energy/``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path


def _summary(rows: list[dict], key: str) -> dict:
    errs = [r[key + "_err_pct"] for r in rows if r.get(key + "_err_pct") is not None]
    if not errs:
        return {"n": 0}
    return {"n": len(errs), "median_abs_pct": statistics.median(abs(e) for e in errs),
            "worst_abs_pct": max(abs(e) for e in errs), "median_pct": statistics.median(errs)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicle", default="bmw i3 60 ah", help="library name or preset (default: bmw i3 60 ah)")
    ap.add_argument("--out", help="output JSON (a .md is written beside it)")
    a = ap.parse_args(argv)

    from rich.progress import track

    from vega_core.drives.energy import drive_energy, read_drive
    from vega_core.energy.climate import bmw_trip_files
    from vega_core.paths import runs_dir
    from vega_core.planners.bench import machine_info
    from vega_core.vehicles.load import load_vehicle

    vp = load_vehicle(a.vehicle)
    mirror = os.environ.get("VEGA_MIRROR")
    files = bmw_trip_files(Path(mirror) if mirror else None)
    t0 = time.perf_counter()
    rows = []
    for f in track(files, description="BMW i3 drives", transient=True):
        log = read_drive(f)  # read once, priced both ways
        r = drive_energy(log, vp, vehicle_name=a.vehicle)
        steady = drive_energy(log, vp, vehicle_name=a.vehicle, speed_changes=False)
        row = {"trip": Path(f).name.split(".")[0], "season": "summer" if "TripA" in Path(f).name else "winter",
               **{k: getattr(r, k) for k in ("energy_kwh", "segments_kwh", "measured_kwh", "ambient_c",
                                             "distance_km", "duration_min")},
               "steady_kwh": steady.segments_kwh}
        for k in ("energy", "segments", "steady"):
            m = r.measured_kwh
            row[k + "_err_pct"] = 100.0 * (row[k + "_kwh"] / m - 1.0) if m and m > 0.05 else None
        rows.append(row)
    doc = {"benchmark": "drive_energy_bmw", "vehicle": a.vehicle, "vehicle_params": vp.to_dict(),
           "trips": len(rows), "wall_s": time.perf_counter() - t0, "machine": machine_info(),
           "summary": {sel: {k: _summary([r for r in rows if sel == "all" or r["season"] == sel], k)
                             for k in ("energy", "segments", "steady")} for sel in ("all", "summer", "winter")},
           "rows": rows}
    out = Path(a.out) if a.out else runs_dir() / "bench_drive_energy" / "drive_energy_bmw.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1))
    lines = [f"# `vega energy` on the {len(rows)} BMW i3 drives of the mirror ({a.vehicle})", "",
             "Error = model / measured battery energy - 1 (measured: `-V x I` of the log integrated). `trace`: the "
             "logged speed sample by sample (acceleration and grade included); `segments`: ~1 km pieces at their "
             "mean speed and net rise, the planner's edge energy with its speed-change energy (each piece from the "
             "one before, town stop-and-go on pieces at town speed); `steady`: the same pieces at steady speed "
             "(before the speed-change term, the paper's model). Each "
             "drive at its own logged mean ambient temperature. Nothing is fitted to these drives (the HVAC curve "
             "of `--ambient-c` was fitted on the heating / A/C power columns of the same 47 trips, not on their "
             "battery energy).", "",
             "| drives | model | n | median \\|err\\| | worst \\|err\\| | median signed |", "|---|---|---|---|---|---|"]
    for sel, s in doc["summary"].items():
        for k, label in (("energy", "trace"), ("segments", "segments (planner)"), ("steady", "segments, steady speed")):
            e = s[k]
            if e.get("n"):
                lines.append(f"| {sel} | {label} | {e['n']} | {e['median_abs_pct']:.1f} % | {e['worst_abs_pct']:.1f} % "
                             f"| {e['median_pct']:+.1f} % |")
    lines += ["", "| trip | season | km | min | ambient deg C | measured kWh | trace kWh | err | segments kWh | err | "
              "steady kWh | err |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        def pct(v):
            return "" if v is None else f"{v:+.1f} %"
        lines.append(f"| {r['trip']} | {r['season']} | {r['distance_km']:.1f} | {r['duration_min']:.0f} | "
                     f"{r['ambient_c']:.1f} | {r['measured_kwh']:.3f} | {r['energy_kwh']:.3f} | "
                     f"{pct(r['energy_err_pct'])} | {r['segments_kwh']:.3f} | {pct(r['segments_err_pct'])} | "
                     f"{r['steady_kwh']:.3f} | {pct(r['steady_err_pct'])} |")
    lines += ["", f"Wall {doc['wall_s']:.0f} s; {doc['machine']}"]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:16]))
    print(f"wrote {out} and {out.with_suffix('.md')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
