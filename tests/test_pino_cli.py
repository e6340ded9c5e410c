"""``vega pino estimate | convergence | baseline`` end to end on the real Tesla log."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vega_core.cli import main
from vega_core.pino.space import PARAM_NAMES
from vega_core.vehicles.load import load_vehicle

TESLA = "driving/tesla_model3/Tesla3_full.csv"


def test_estimate_json_and_vehicle_file(mirror, tmp_path, capsys):
    veh = tmp_path / "car.json"
    assert main(["pino", "estimate", "--csv", str(mirror / TESLA), "--t1", "757", "--json",
                 "--save-vehicle", str(veh)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(PARAM_NAMES) | {"A_m2"} <= set(out["params"])
    assert {"mae_w", "rmse_w", "r2"} <= set(out["fit"])
    vp = load_vehicle(veh)  # what 'vega plan --vehicle FILE' uses
    assert vp.A_m2 == 2.22 and vp.Cd == pytest.approx(out["params"]["Cd"])


def test_estimate_text_and_bad_input(mirror, tmp_path, capsys):
    assert main(["pino", "estimate", "--csv", str(mirror / TESLA), "--t1", "300"]) == 0
    text = capsys.readouterr().out
    assert "R^2" in text and "m_kg" in text
    assert main(["pino", "estimate", "--csv", str(mirror / TESLA), "--t1", "60"]) == 2
    assert "too short" in capsys.readouterr().err


def test_convergence_rrd(mirror, tmp_path, capsys):
    import rerun as rr

    rrd = tmp_path / "conv.rrd"
    assert main(["pino", "convergence", "--csv", str(mirror / TESLA), "--rrd", str(rrd), "--step-s", "120",
                 "--max-s", "600", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["window_s"] == [120.0, 240.0, 360.0, 480.0, 600.0]
    assert rrd.with_suffix(".svg").read_text().startswith("<svg")
    paths = {c.entity_path for c in rr.chunk.RrdReader(rrd).stream()}
    assert {f"/pino/params/{k}" for k in PARAM_NAMES} <= paths and "/pino/fit/mae_w" in paths
    rerun_bin = Path(sys.executable).parent / "rerun"
    if rerun_bin.is_file():
        r = subprocess.run([str(rerun_bin), "rrd", "verify", str(rrd)], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 0, r.stderr
    assert np.isfinite(res["mae_w"]).all()
    assert np.isfinite(res["rmse_w"]).all() and "/pino/fit/rmse_w" in paths  # was printed as nan


def test_convergence_text_output_has_finite_fit(mirror, tmp_path, capsys):
    assert main(["pino", "convergence", "--csv", str(mirror / TESLA), "--rrd", str(tmp_path / "c.rrd"),
                 "--step-s", "300", "--max-s", "300"]) == 0
    out = capsys.readouterr().out
    assert "RMSE" in out and "nan" not in out


def test_baseline_command(mirror, capsys):
    base = mirror / "driving/tesla_model3"
    assert main(["pino", "baseline", "--csv", str(base / "tesla3_train.csv"), "--test-csv",
                 str(base / "tesla3_test.csv"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["least_squares"]["fit_test"]["r2"] > 0.95 and out["pino"]["fit_test"]["r2"] > 0.97


def test_train_tiny_then_estimate_with_it(mirror, tmp_path, capsys):
    """'vega pino train --tiny' writes a checkpoint (+ config/metrics JSON) that 'estimate --checkpoint' uses."""
    ck = tmp_path / "tiny.pt"
    assert main(["pino", "train", "--tiny", "--out", str(ck)]) == 0
    meta = json.loads(ck.with_suffix(".json").read_text())
    h = meta["metrics"]["history"]
    assert meta["metrics"]["n_real_windows"] > 0 and meta["metrics"]["n_synthetic_windows"] == 24
    assert h[-1]["loss"] < h[0]["loss"] and meta["config"]["steps"] == 40
    capsys.readouterr()
    assert main(["pino", "estimate", "--csv", str(mirror / TESLA), "--t1", "300", "--checkpoint", str(ck),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fit"]["r2"] > 0.9
