"""The one error path of ``vega`` (exit 0 ok, 1 infeasible, 2 bad input, 3 internal), strict JSON output,
refusing to overwrite inputs, marked infeasible exports and all-or-nothing export writes (issue 16, 3-4).

Real data: every plan runs on the fr graph built from the mirror.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest

from vega_core import cli

PARIS_TOULOUSE = ["plan", "--region", "fr", "--from", "Paris", "--to", "Toulouse"]
GPX_NS = {"g": "http://www.topografix.com/GPX/1/1"}
GOOD_VEHICLE = {"Cd": 0.23, "Crr": 0.01, "m_kg": 1850.0, "A_m2": 2.22, "P_aux_w": 300.0, "eta": 0.9, "mu": 0.6,
                "battery_kwh": 75.0}


def strict_loads(text: str):
    """json.loads that refuses NaN / Infinity / -Infinity tokens."""
    def refuse(c):
        raise ValueError(f"non-strict JSON constant {c}")

    return json.loads(text, parse_constant=refuse)


def run(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def assert_bad_input(rc, err, *words):
    assert rc == 2, err
    lines = [x for x in err.strip().splitlines() if x.startswith("vega")]
    assert lines, err
    msg = lines[-1]
    for w in words:
        assert w.lower() in msg.lower(), msg
    assert "Traceback" not in err


@pytest.fixture(autouse=True)
def _fr(graph_fr, monkeypatch):
    """Build the real fr graph once; never run with debug tracebacks unless a test asks."""
    monkeypatch.delenv("VEGA_DEBUG", raising=False)


# ------------------------------------------------------------------------------------------------ exit codes
def test_help_documents_exit_codes(capsys):
    rc, out, _ = run(capsys, ["--help"])
    assert rc == 0
    out = " ".join(out.split())
    assert "exit codes:" in out and "2 bad input" in out and "3 internal error" in out and "1 infeasible" in out


def test_feasible_exit_0_and_strict_json(capsys):
    rc, out, _ = run(capsys, PARIS_TOULOUSE + ["--planner", "optimal", "--json"])
    assert rc == 0
    d = strict_loads(out)
    assert d["feasible"] is True and d["metrics"]["total_h"] > 0
    assert "non_finite" not in d


@pytest.mark.parametrize("planner", ["astar", "optimal", "dijkstra"])
def test_infeasible_exit_1_and_strict_json(capsys, planner):
    # the paper's setting (reserve 0, 2022 chargers): 1 % reaches no charger; with the 2026 list and the defaults
    # a Paris Supercharger is in reach (and --soc 1 is below the default 10 % reserve: bad input)
    rc, out, _ = run(capsys, PARIS_TOULOUSE + ["--planner", planner, "--soc", "1", "--paper", "--json"])
    assert rc == 1
    assert "Infinity" not in out and "NaN" not in out
    d = strict_loads(out)
    assert d["feasible"] is False and d["reason"]
    if planner in ("astar", "optimal"):  # the search cost of a failed search is infinite: null, never Infinity
        assert d["options"]["search_cost"] is None
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--planner", planner, "--soc", "1"])
    assert_bad_input(rc, err, "initial SoC", "reserve")


def test_tiny_battery_vehicle_is_infeasible_and_strict(capsys, tmp_path):
    veh = tmp_path / "tiny.json"
    veh.write_text(json.dumps(dict(GOOD_VEHICLE, battery_kwh=1.0)))
    rc, out, _ = run(capsys, PARIS_TOULOUSE + ["--planner", "astar", "--vehicle", str(veh), "--reserve", "20",
                                               "--json"])
    assert rc == 1
    d = strict_loads(out)
    assert d["feasible"] is False and d["reason"]


def test_internal_error_exit_3(capsys, monkeypatch):
    import vega_core.planners.cli as pcli

    def boom(args):
        raise KeyError("bug")

    monkeypatch.setattr(pcli, "cmd_plan", boom)
    rc, _, err = run(capsys, PARIS_TOULOUSE)
    assert rc == 3
    assert "internal error" in err and "VEGA_DEBUG=1" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    monkeypatch.setenv("VEGA_DEBUG", "1")
    rc, _, err = run(capsys, PARIS_TOULOUSE)
    assert rc == 3 and "Traceback" in err and "KeyError" in err


@pytest.mark.parametrize("exc", [ValueError("bad checkpoint file x.pt: not a vega checkpoint"),
                                 FileNotFoundError(2, "No such file or directory", "x.pt"),
                                 PermissionError(13, "Permission denied", "x.pt"),
                                 UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"),
                                 EOFError("Compressed file ended before the end-of-stream marker was reached")])
def test_user_errors_exit_2(capsys, monkeypatch, exc):
    import vega_core.planners.cli as pcli

    def fail(args):
        raise exc

    monkeypatch.setattr(pcli, "cmd_plan", fail)
    rc, _, err = run(capsys, PARIS_TOULOUSE)
    assert_bad_input(rc, err, "vega: error:")
    assert len(err.strip().splitlines()) == 1


def test_non_checkpoint_policy_file_exit_2(capsys, monkeypatch, tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"this is not a checkpoint\n" * 10)
    monkeypatch.setenv("VEGA_POLICY", str(junk))
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--planner", "vega"])
    assert_bad_input(rc, err, "vega: error:")


# ------------------------------------------------------------------------------------------------ NaN / inf / types
@pytest.mark.parametrize("flag,value", [("--soc", "nan"), ("--overhead", "nan"), ("--overhead", "inf"),
                                        ("--reserve", "-inf"), ("--cap", "NaN"), ("--soc", "abc"),
                                        ("--overhead", "-Infinity")])
def test_non_finite_flags_refused(capsys, flag, value):
    rc, out, err = run(capsys, PARIS_TOULOUSE + [f"{flag}={value}"])
    assert rc == 2, out
    assert flag in err and value in err
    assert "feasible" not in out


def test_overhead_nan_never_feasible(capsys):
    rc, out, _ = run(capsys, PARIS_TOULOUSE + ["--overhead", "nan", "--json"])
    assert rc == 2 and out == ""


def test_bench_runs_flag_validated(capsys):
    rc, _, err = run(capsys, ["bench", "--quick", "--runs", "0"])
    assert rc == 2 and "--runs" in err


@pytest.mark.parametrize("content", [
    "[1, 2, 3]", '"model3"', "null", "true", "42",
    json.dumps(dict(GOOD_VEHICLE, Cd="abc")),
    json.dumps(dict(GOOD_VEHICLE, Cd=[1])),
    json.dumps(dict(GOOD_VEHICLE, m_kg=None)),
    json.dumps(dict(GOOD_VEHICLE, eta=True)),
    json.dumps(dict(GOOD_VEHICLE, name=5)),
    json.dumps(dict(GOOD_VEHICLE, Cd=float("nan"))),  # the NaN token Python's json accepts
    json.dumps(dict(GOOD_VEHICLE, battery_kwh=float("inf"))),
    json.dumps(dict(GOOD_VEHICLE, P_aux_w=float("-inf"))),
    json.dumps({"vehicle": None}),
    '{"Cd": 0.23,',  # truncated
])
def test_bad_vehicle_files_exit_2(capsys, tmp_path, content):
    veh = tmp_path / "car.json"
    veh.write_text(content)
    rc, out, err = run(capsys, PARIS_TOULOUSE + ["--vehicle", str(veh)])
    assert_bad_input(rc, err, "vehicle")
    assert len(err.strip().splitlines()) == 1 and out == ""


def test_binary_vehicle_file_exit_2(capsys, tmp_path):
    veh = tmp_path / "car.json"
    veh.write_bytes(b"\xff\xfe\x00\x81garbage")
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--vehicle", str(veh)])
    assert_bad_input(rc, err, "vehicle")


def test_vehicle_directory_exit_2(capsys, tmp_path):
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--vehicle", str(tmp_path)])
    assert_bad_input(rc, err, "vehicle")


# ------------------------------------------------------------------------------------------------ paths
@pytest.mark.parametrize("opt", ["--geojson", "--gpx"])
def test_export_to_directory_exit_2(capsys, tmp_path, opt):
    rc, out, err = run(capsys, PARIS_TOULOUSE + [opt, str(tmp_path)])
    assert_bad_input(rc, err, opt, "directory")
    assert list(tmp_path.iterdir()) == [] and out == ""


@pytest.mark.parametrize("path", ["/proc/vega-trip.geojson", "/proc/self/status", "/proc"])
def test_export_under_proc_exit_2(capsys, path):
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--geojson", path])
    assert_bad_input(rc, err, "--geojson")


def test_export_missing_folder_exit_2(capsys, tmp_path):
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--gpx", str(tmp_path / "nope" / "t.gpx")])
    assert_bad_input(rc, err, "does not exist")


def test_cache_path_is_a_file_exit_2(capsys, tmp_path, monkeypatch):
    f = tmp_path / "cache"
    f.write_text("not a folder")
    monkeypatch.setenv("VEGA_CACHE", str(f))
    rc, _, err = run(capsys, PARIS_TOULOUSE)
    assert_bad_input(rc, err, "VEGA_CACHE", "folder")
    rc, _, err = run(capsys, ["data", "info", "fr", "--json"])
    assert_bad_input(rc, err, "VEGA_CACHE")
    # a cache folder *below* a file: the OS error is explained too
    monkeypatch.setenv("VEGA_CACHE", str(f / "sub"))
    rc, _, err = run(capsys, ["data", "build", "fr"])
    assert_bad_input(rc, err, str(f / "sub"))
    assert f.read_text() == "not a folder"


# ------------------------------------------------------------------------------------------------ inputs are safe
@pytest.mark.parametrize("opt", ["--geojson", "--gpx"])
def test_export_onto_vehicle_file_refused(capsys, tmp_path, opt):
    veh = tmp_path / "car.json"
    text = json.dumps(GOOD_VEHICLE)
    veh.write_text(text)
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--vehicle", str(veh), opt, str(veh)])
    assert_bad_input(rc, err, "input")
    assert veh.read_text() == text
    # the same file through another spelling and a symlink
    link = tmp_path / "link.json"
    link.symlink_to(veh)
    for other in (str(tmp_path / "." / "car.json"), str(link)):
        rc, _, err = run(capsys, PARIS_TOULOUSE + ["--vehicle", str(veh), opt, other])
        assert_bad_input(rc, err, "input")
    assert veh.read_text() == text


def test_geojson_and_gpx_same_file_refused(capsys, tmp_path):
    out = tmp_path / "trip.out"
    rc, _, err = run(capsys, PARIS_TOULOUSE + ["--geojson", str(out), "--gpx", str(out)])
    assert_bad_input(rc, err, "--gpx")
    assert not out.exists()


def test_failing_gpx_leaves_no_geojson(capsys, tmp_path):
    gj = tmp_path / "trip.geojson"
    rc, _, _ = run(capsys, PARIS_TOULOUSE + ["--geojson", str(gj), "--gpx", str(tmp_path / "no" / "t.gpx")])
    assert rc == 2 and not gj.exists()
    gj.write_text("old")
    rc, _, _ = run(capsys, PARIS_TOULOUSE + ["--geojson", str(gj), "--gpx", str(tmp_path)])
    assert rc == 2 and gj.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trip.geojson"]  # no temp files left behind


def test_write_failure_mid_way_is_all_or_nothing(tmp_path, monkeypatch):
    import os

    from vega_core import io as vio

    a, b = tmp_path / "a.geojson", tmp_path / "b.gpx"
    a.write_text("old a")
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        raise OSError(28, "No space left on device", str(dst))

    monkeypatch.setattr(vio.os, "replace", flaky)
    with pytest.raises(OSError):
        vio.atomic_write_texts([(a, "new a"), (b, "new b")])
    monkeypatch.setattr(vio.os, "replace", real)
    assert a.read_text() == "old a" and not b.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.geojson"]


# ------------------------------------------------------------------------------------------------ exports
def test_infeasible_exports_are_marked(capsys, tmp_path):
    gj, gpx = tmp_path / "trip.geojson", tmp_path / "trip.gpx"
    rc, _, _ = run(capsys, PARIS_TOULOUSE + ["--planner", "optimal", "--soc", "1", "--paper", "--geojson", str(gj),
                                             "--gpx", str(gpx)])
    assert rc == 1
    g = strict_loads(gj.read_text())
    route = g["features"][0]["properties"]
    assert g["feasible"] is False and route["feasible"] is False and route["reason"]
    root = ET.fromstring(gpx.read_text())
    descs = [d.text for d in root.iter("{http://www.topografix.com/GPX/1/1}desc")]
    assert any("INFEASIBLE" in (d or "") and route["reason"][:30] in d for d in descs)


def test_feasible_exports_are_marked(capsys, tmp_path):
    gj, gpx = tmp_path / "trip.geojson", tmp_path / "trip.gpx"
    rc, _, _ = run(capsys, PARIS_TOULOUSE + ["--geojson", str(gj), "--gpx", str(gpx)])
    assert rc == 0
    g = strict_loads(gj.read_text())
    assert g["feasible"] is True and g["features"][0]["properties"]["feasible"] is True
    assert "reason" not in g["features"][0]["properties"]
    root = ET.fromstring(gpx.read_text())
    assert len(root.findall(".//g:trkpt", GPX_NS)) > 10
    assert "feasible" in root.find("g:metadata/g:desc", GPX_NS).text


def test_data_json_outputs_are_strict(capsys):
    rc, out, _ = run(capsys, ["data", "info", "fr", "--json"])
    assert rc == 0 and strict_loads(out)["nodes"] > 0
    rc, out, _ = run(capsys, ["data", "sources", "--json"])
    assert rc == 0 and strict_loads(out)


def test_train_outputs_checked_before_training(capsys, tmp_path):
    rc, _, err = run(capsys, ["train", "--config", "tiny", "--out", str(tmp_path)])
    assert_bad_input(rc, err, "--out", "directory")
    same = tmp_path / "p.pt"
    rc, _, err = run(capsys, ["train", "--config", "tiny", "--out", str(same), "--checkpoint", str(same)])
    assert_bad_input(rc, err, "--checkpoint", "same file")
    veh = tmp_path / "car.json"
    veh.write_text(json.dumps(GOOD_VEHICLE))
    rc, _, err = run(capsys, ["train", "--config", "tiny", "--vehicle", str(veh), "--out", str(veh)])
    assert_bad_input(rc, err, "--vehicle")
    assert veh.read_text() == json.dumps(GOOD_VEHICLE) and sorted(p.name for p in tmp_path.iterdir()) == ["car.json"]


def test_non_checkpoint_pino_operator_exit_2(capsys, tmp_path, mirror):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"junk\n" * 10)
    rc, _, err = run(capsys, ["pino", "estimate", "--csv", str(mirror / "driving/tesla_model3/tesla3_train.csv"),
                              "--no-refine", "--checkpoint", str(junk)])
    assert_bad_input(rc, err, "checkpoint")


def test_help_does_not_import_torch():
    """``vega --help``, ``vega plan --help`` and ``vega train --help`` stay light (issue 14: no torch, no numba;
    issue 29: no numpy either)."""
    import subprocess
    import sys

    for argv in (["--help"], ["plan", "--help"], ["train", "--help"]):
        code = (f"import sys; from vega_core.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
                "heavy = [m for m in ('numpy', 'torch', 'numba', 'scipy') if m in sys.modules]\n"
                "assert not heavy, heavy")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert r.returncode == 0, (argv, r.stderr[-500:])
