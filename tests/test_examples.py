"""Smoke tests: the example scripts run end to end on real data (France, small)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import REPO

EXAMPLES = REPO / "examples"


def _run(*args: str) -> str:
    out = subprocess.run([sys.executable, *args], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def test_plan_example_on_france():
    text = _run(str(EXAMPLES / "plan_sf_ny.py"), "--region", "fr", "--from", "Paris", "--to", "Toulouse")
    for planner in ("optimal", "astar", "dijkstra"):
        row = next(line for line in text.splitlines() if line.startswith(planner))
        assert "failed" not in row and "INFEASIBLE" not in row


def test_estimate_then_plan_example(mirror: Path):
    csv = mirror / "driving" / "tesla_model3" / "tesla3_train.csv"
    text = _run(str(EXAMPLES / "estimate_then_plan.py"), "--csv", str(csv))
    assert "PINO estimate" in text and "optimal Paris -> Toulouse (fr): feasible" in text


def test_batch_fleet_example(tmp_path):
    text = _run(str(EXAMPLES / "batch_fleet.py"), "--region", "fr", "--pairs", "4", "--workers", "1", "--out",
                str(tmp_path / "fleet.csv"))
    assert "4 pairs planned" in text and (tmp_path / "fleet.csv").is_file()
    assert next(line for line in text.splitlines() if line.startswith("optimal")).split()[1] == "4/4"
