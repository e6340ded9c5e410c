"""Estimate a car's parameters from a real drive log with the PINO, then plan a trip with them.

    VEGA_MIRROR=../shared/data .venv/bin/python examples/estimate_then_plan.py \
        --csv ../shared/data/driving/tesla_model3/tesla3_train.csv --region fr --from Paris --to Toulouse
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from vega_core.cli import main as vega


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", required=True, help="Tesla Model 3 or BMW i3 log (format detected from the header)")
    ap.add_argument("--region", default="fr")
    ap.add_argument("--from", dest="from_", default="Paris")
    ap.add_argument("--to", default="Toulouse")
    args = ap.parse_args()

    vehicle = Path(tempfile.mkdtemp()) / "my_car.json"
    vega(["pino", "estimate", "--csv", args.csv, "--save-vehicle", str(vehicle)])
    print(json.dumps(json.loads(vehicle.read_text()), indent=2)[:600])
    for planner in ("optimal", "dijkstra"):
        vega(["plan", "--region", args.region, "--from", args.from_, "--to", args.to,
              "--planner", planner, "--vehicle", str(vehicle)])


if __name__ == "__main__":
    main()
