"""The all-networks vs Tesla-only benchmark (``benchmarks/bench_networks.py``) in its smallest configuration: one
French pair, a Tesla and the CHAdeMO-only Nissan Leaf, the exact planners."""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_networks  # noqa: E402


def test_one_pair_two_cars_both_charger_sets(mirror, tmp_path):
    out = tmp_path / "networks_fr.json"
    cars = "tesla-model-3-long-range-awd-2024,nissan-leaf-40-kwh-2022"
    assert bench_networks.main(["--pairs", "1", "--value-pairs", "1", "--cars", cars, "--planners", "astar,optimal",
                                "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert out.with_suffix(".md").is_file()
    assert doc["trips_per_set"] == 4 and len(doc["rows"]) == 4
    for p in ("astar", "optimal"):
        s = doc["speed"][p]
        assert s["2026"]["n"] == s["all"]["n"] == 2
        assert s["2026"]["feasible_by_car"]["nissan-leaf-40-kwh-2022"] == 0  # no CHAdeMO at a Supercharger
        assert s["all"]["feasible_by_car"]["nissan-leaf-40-kwh-2022"] == 1
        assert s["target_p90"]["pass"] is not None and s["ratio_median"] > 0
    v = doc["value"]["by_car"]
    assert v["nissan-leaf-40-kwh-2022"]["arrive_only_with_all"]["n"] == 1
    tesla = v["tesla-model-3-long-range-awd-2024"]
    assert tesla["arrived_both_ways"] == 1 and tesla["saved_h_mean"] >= -1e-6  # more sites never slow optimal
    assert tesla["detour_drive_h_mean"]["2026"] >= 0.0 and not tesla["all_slower_than_tesla_only"]
