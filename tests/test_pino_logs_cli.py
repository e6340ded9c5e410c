"""``vega pino estimate`` refuses bad input instead of crashing, lying or destroying files (issue 16), on the real
Tesla log and variants of it made in tmp_path."""

from __future__ import annotations

import json

import pytest

from vega_core.cli import main
from vega_core.vehicles.load import load_vehicle

TESLA = "driving/tesla_model3/Tesla3_full.csv"
BMW = "driving/bmw_i3/TripB02.csv.gz"


@pytest.fixture
def tesla_copy(mirror, tmp_path):
    p = tmp_path / "Tesla3_full.csv"
    p.write_bytes((mirror / TESLA).read_bytes())
    return p


def _estimate(*args):
    return main(["pino", "estimate", *map(str, args)])


def test_save_vehicle_refuses_to_overwrite_the_log(tesla_copy, capsys):
    before = tesla_copy.read_bytes()
    assert _estimate("--csv", tesla_copy, "--t1", "300", "--save-vehicle", tesla_copy) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    assert tesla_copy.read_bytes() == before
    link = tesla_copy.with_name("link.csv")
    link.symlink_to(tesla_copy)
    assert _estimate("--csv", link, "--t1", "300", "--save-vehicle", tesla_copy) == 2
    assert tesla_copy.read_bytes() == before


def test_save_vehicle_to_a_folder_or_missing_folder(mirror, tmp_path, capsys):
    assert _estimate("--csv", mirror / TESLA, "--t1", "300", "--save-vehicle", tmp_path) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "Traceback" not in err
    assert _estimate("--csv", mirror / TESLA, "--t1", "300", "--save-vehicle", tmp_path / "no" / "car.json") == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize("kwh", ["0", "-5", "0.4", "1000", "nan", "inf"])
def test_bad_battery_kwh_refused_before_any_work(mirror, tmp_path, capsys, kwh):
    """Was: 0 silently became 75 kWh, -5 wrote a file that 'vega plan' rejected later."""
    out = tmp_path / "car.json"
    assert _estimate("--csv", mirror / TESLA, "--t1", "300", "--battery-kwh", kwh, "--save-vehicle", out) == 2
    assert not out.exists()
    assert "battery" in capsys.readouterr().err.lower() or kwh in ("nan", "inf")


def test_battery_kwh_given_is_used_and_plan_accepts_the_file(mirror, tmp_path, capsys):
    out = tmp_path / "car.json"
    assert _estimate("--csv", mirror / TESLA, "--t1", "300", "--battery-kwh", "60", "--save-vehicle", out) == 0
    assert load_vehicle(out).battery_kwh == 60.0
    assert json.loads(out.read_text())["params"]["battery_kwh"] == 60.0
    assert not list(tmp_path.glob(".car.json.*"))  # atomic write leaves no temp file


def test_flipped_power_sign_refused_without_force(tesla_copy, tmp_path, capsys):
    """A log with the power sign flipped fits with R^2 < 0 and was saved with only a warning."""
    lines = tesla_copy.read_text().splitlines()
    hdr = lines[0].split(",")
    k = hdr.index("BatteryPower")
    flipped = [lines[0]]
    for ln in lines[1:]:
        f = ln.split(",")
        f[k] = repr(-float(f[k]))
        flipped.append(",".join(f))
    bad = tmp_path / "flipped.csv"
    bad.write_text("\n".join(flipped) + "\n")
    out = tmp_path / "car.json"
    assert _estimate("--csv", bad, "--save-vehicle", out, "--json") == 2
    err = capsys.readouterr().err
    assert "sign looks flipped" in err and "--force" in err and "Traceback" not in err
    assert not out.exists()
    with pytest.warns(UserWarning, match="kept because of --force"):
        assert _estimate("--csv", bad, "--save-vehicle", out, "--json", "--force") == 0
    res = json.loads(capsys.readouterr().out)
    assert res["fit"]["r2"] < 0 and "flipped" in res["warnings"][0]
    assert json.loads(out.read_text())["warnings"] == res["warnings"]


def test_truncated_gzip_log_is_bad_input(mirror, tmp_path, capsys):
    raw = (mirror / BMW).read_bytes()
    trunc = tmp_path / "TripB02.csv.gz"
    trunc.write_bytes(raw[: len(raw) // 3])
    assert _estimate("--csv", trunc) == 2
    err = capsys.readouterr().err
    assert "TripB02.csv.gz" in err and "truncated" in err and "Traceback" not in err


def test_shuffled_and_bom_logs_estimate_like_the_original(mirror, tesla_copy, tmp_path, capsys):
    assert _estimate("--csv", tesla_copy, "--t1", "300", "--json") == 0
    ref = json.loads(capsys.readouterr().out)
    lines = tesla_copy.read_text().splitlines()
    odd = tmp_path / "odd.csv"
    odd.write_bytes(b"\xef\xbb\xbf" + "\n".join([lines[0], *reversed(lines[1:])]).encode() + b"\n")
    assert _estimate("--csv", odd, "--t1", "300", "--json") == 0
    got = json.loads(capsys.readouterr().out)
    got["params"].pop("name")
    ref["params"].pop("name")
    assert got["params"] == ref["params"] and got["fit"] == ref["fit"]
    assert got["log"]["rows_out_of_order"] == len(lines) - 2


def test_stray_time_stamp_end_to_end(tesla_copy, tmp_path, capsys):
    """One row at Time=1e12 (used to crash) and the default window still ends at the log's last sample."""
    lines = tesla_copy.read_text().splitlines()
    f = lines[-1].split(",")
    lines.append(",".join(["1e12", *f[1:]]))
    p = tmp_path / "stray.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.warns(UserWarning, match="left out of the grid"):
        assert _estimate("--csv", p, "--t0", "600", "--json") == 0
    res = json.loads(capsys.readouterr().out)
    assert res["log"]["cut_gaps"] == 1 and 355 < res["log"]["duration_s"] < 360


def test_convergence_outputs_never_overwrite_the_log(tesla_copy, tmp_path, capsys):
    before = tesla_copy.read_bytes()
    assert main(["pino", "convergence", "--csv", str(tesla_copy), "--rrd", str(tesla_copy)]) == 2
    assert main(["pino", "convergence", "--csv", str(tesla_copy), "--rrd", str(tmp_path / "c.rrd"),
                 "--svg", str(tesla_copy)]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    assert tesla_copy.read_bytes() == before and not (tmp_path / "c.rrd").exists()
