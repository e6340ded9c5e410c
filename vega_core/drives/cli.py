"""``vega energy``: the battery energy of a logged drive, as the trace and as the planner prices it
(:mod:`vega_core.drives.energy`)."""

from __future__ import annotations

import argparse
import json


def _cmd_energy(args) -> int:
    from vega_core.drives.energy import drive_energy
    from vega_core.io import sanitize_json

    res = drive_energy(args.log, args.vehicle, ambient_c=args.ambient_c, vehicle_name=args.vehicle,
                       speed_changes=not args.steady_speed)
    if args.json:
        print(json.dumps(sanitize_json(res.to_dict()), allow_nan=False))
        return 0
    amb = f"{res.ambient_c:.1f} deg C" if res.ambient_c is not None else "the vehicle's constant auxiliary power"
    print(f"{res.log} ({res.source}): {res.distance_km:.1f} km in {res.duration_min:.1f} min, {res.vehicle}, {amb}"
          + ("" if res.grade else ", flat (no elevation)"))
    print(f"  trace     {res.energy_kwh:7.3f} kWh  ({1000 * res.energy_kwh / res.distance_km:.0f} Wh/km)")
    print(f"  segments  {res.segments_kwh:7.3f} kWh  ({res.segments} pieces of ~1 km at their mean speed, as the "
          "planner prices edges)")
    if res.measured_kwh is not None:
        err = 100.0 * (res.energy_kwh / res.measured_kwh - 1.0) if res.measured_kwh > 0 else float("nan")
        print(f"  measured  {res.measured_kwh:7.3f} kWh  (the log's battery power; trace {err:+.1f} %)")
    return 0


def register(subparsers) -> None:
    """Add the ``energy`` command."""
    from vega_core.io import finite_float

    p = subparsers.add_parser("energy", help="battery energy of a logged drive (trace, as planned, measured)",
                              description=__doc__.replace("``", "") + " Logs: the BMW i3 (TUM) and Tesla formats, "
                              "or a CSV of time_s, speed_kmh (or speed_ms / speed_mph) and optional elevation_m.",
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log", required=True, metavar="FILE", help="the drive log (CSV, optionally .gz)")
    p.add_argument("--vehicle", default="model3-pino",
                   help="vehicle: a preset, a library name (vega vehicles list) or a JSON file (default model3-pino)")
    p.add_argument("--ambient-c", type=finite_float, default=None, metavar="T",
                   help="ambient temperature, deg C (default: the log's own, else the vehicle's constant P_aux)")
    p.add_argument("--steady-speed", action="store_true",
                   help="segments_kwh at steady speed (the paper's model), without the speed-change energy")
    p.add_argument("--json", action="store_true", help="print one JSON object (energy_kwh, segments_kwh, "
                   "measured_kwh, ambient_c, distance_km, ...)")
    p.set_defaults(func=_cmd_energy)
