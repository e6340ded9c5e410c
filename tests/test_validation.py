"""NaN, infinity and wrong types are refused at every numeric input; JSON output is always strict (issue 16, 3)."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import fields

import numpy as np
import pytest

from vega_core.energy.physics import VehicleParams
from vega_core.io import (
    atomic_write_text,
    check_not_input,
    check_output_path,
    finite_float,
    non_finite_fields,
    sanitize_json,
    strict_json,
)
from vega_core.planners.trip import PlanOptions, Step, Trip
from vega_core.vehicles.load import load_vehicle

GOOD = {"Cd": 0.23, "Crr": 0.01, "m_kg": 1850.0, "A_m2": 2.22, "P_aux_w": 300.0, "eta": 0.9, "mu": 0.6,
        "battery_kwh": 75.0}


def strict_loads(text: str):
    def refuse(c):
        raise ValueError(f"non-strict JSON constant {c}")

    return json.loads(text, parse_constant=refuse)


# ------------------------------------------------------------------------------------------------ PlanOptions
@pytest.mark.parametrize("name", [f.name for f in fields(PlanOptions)])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_plan_options_refuse_non_finite(name, bad):
    with pytest.raises(ValueError, match=name):
        PlanOptions.paper(**{name: bad})


@pytest.mark.parametrize("bad", ["80", None, [80.0], True])
def test_plan_options_refuse_wrong_types(bad):
    with pytest.raises(ValueError, match="must be a number"):
        PlanOptions.paper(initial_soc_pct=bad)


def test_plan_options_accept_numbers():
    o = PlanOptions.paper(initial_soc_pct=60, reserve_pct=np.float32(10.0), charge_cap_pct=80.0, stop_overhead_min=5)
    assert o.initial_soc_pct == 60


def test_api_options_checked(graph_fr):
    from vega_core.planners.api import plan

    with pytest.raises(ValueError, match="PlanOptions"):
        plan(graph_fr, 0, 1, options="fast")
    with pytest.raises(ValueError, match="plan options"):
        plan(graph_fr, 0, 1, options={"soc": 50})
    with pytest.raises(ValueError, match="stop_overhead_min"):
        plan(graph_fr, 0, 1, options={"stop_overhead_min": math.nan})
    with pytest.raises(ValueError, match="vehicle"):
        plan(graph_fr, 0, 1, vehicle=42)
    with pytest.raises(ValueError, match="Cd"):
        plan(graph_fr, 0, 1, vehicle=dict(GOOD, Cd=math.inf))


# ------------------------------------------------------------------------------------------------ vehicles
@pytest.mark.parametrize("key", list(GOOD))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_vehicle_refuses_non_finite(key, bad):
    with pytest.raises(ValueError, match=key):
        VehicleParams.from_dict(dict(GOOD, **{key: bad}))
    with pytest.raises(ValueError, match=key):  # the dataclass range checks refuse them too
        VehicleParams(**dict(GOOD, **{key: bad}))


@pytest.mark.parametrize("bad", ["abc", "0.23", [1], None, True, {"x": 1}])
def test_vehicle_refuses_wrong_types(bad):
    with pytest.raises(ValueError, match="Cd"):
        VehicleParams.from_dict(dict(GOOD, Cd=bad))


@pytest.mark.parametrize("bad", [[1, 2], "model3", None, 3.5])
def test_vehicle_from_dict_refuses_non_objects(bad):
    with pytest.raises(ValueError, match="JSON object"):
        VehicleParams.from_dict(bad)


@pytest.mark.parametrize("text", ['{"Cd": NaN, "Crr": 0.01, "m_kg": 1850, "A_m2": 2.22, "P_aux_w": 300, '
                                  '"eta": 0.9, "mu": 0.6, "battery_kwh": 75}',
                                  '{"vehicle": {"Cd": Infinity, "Crr": 0.01, "m_kg": 1850, "A_m2": 2.22, '
                                  '"P_aux_w": 300, "eta": 0.9, "mu": 0.6, "battery_kwh": 75}}',
                                  "[]", "null", '"x"'])
def test_load_vehicle_refuses_bad_files(tmp_path, text):
    p = tmp_path / "car.json"
    p.write_text(text)
    with pytest.raises(ValueError, match="vehicle|Cd"):
        load_vehicle(str(p))


def test_load_vehicle_accepts_good_file_with_bom(tmp_path):
    p = tmp_path / "car.json"
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps({"params": GOOD}).encode())
    v = load_vehicle(str(p))
    assert v.Cd == 0.23 and v.name == "car"


# ------------------------------------------------------------------------------------------------ CLI numbers
@pytest.mark.parametrize("text", ["nan", "NaN", "inf", "-inf", "Infinity", "1e999", "abc", ""])
def test_finite_float_refuses(text):
    with pytest.raises(argparse.ArgumentTypeError):
        finite_float(text)


def test_finite_float_accepts():
    assert finite_float("12.5") == 12.5 and finite_float("-3") == -3.0 and finite_float("1e3") == 1000.0


def test_train_float_flags_refuse_nan(capsys):
    from vega_core import cli

    assert cli.main(["train", "--learning-rate", "nan"]) == 2
    assert "--learning-rate" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------ strict JSON
def test_sanitize_json_replaces_non_finite_recursively():
    obj = {"a": math.inf, "b": [1.0, math.nan, {"c": -math.inf}], "d": np.float32("nan"), "e": np.arange(2),
           "f": (np.int64(3), True), "g": "inf"}
    out = sanitize_json(obj)
    assert out == {"a": None, "b": [1.0, None, {"c": None}], "d": None, "e": [0, 1], "f": [3, True], "g": "inf"}
    assert non_finite_fields(obj) == {"a": "inf", "b[1]": "nan", "b[2].c": "-inf", "d": "nan"}
    assert strict_loads(strict_json(obj)) == out


def _trip(feasible: bool, **options) -> Trip:
    steps = [Step("move", 1, 45.1, 2.0, 10.0, 100.0, 1.5, 0.1, 78.0),
             Step("charge", 1, 45.1, 2.0, 0.0, 0.0, 0.0, 0.05, 80.0)]
    return Trip("optimal", "test", {"name": "car"}, feasible, {"lat": 45.0, "lon": 2.0, "node": 0},
                {"lat": 45.1, "lon": 2.0, "node": 1}, 80.0, steps, reason="" if feasible else "no route",
                options=options)


def test_trip_json_is_strict_with_reason_for_nulls():
    t = _trip(False, search_cost=math.inf, other=math.nan)
    d = strict_loads(t.to_json())
    assert d["options"]["search_cost"] is None and d["options"]["other"] is None
    assert "no route" in d["non_finite"]["options.search_cost"] and "nan" in d["non_finite"]["options.other"]
    assert d["reason"] == "no route"
    assert strict_loads(json.dumps(t.to_dict(), allow_nan=False)) == d
    assert strict_loads(json.dumps(t.to_geojson(), allow_nan=False))["feasible"] is False
    assert "non_finite" not in strict_loads(_trip(True, search_cost=1.5).to_json())


def test_trip_exports_mark_feasibility():
    import xml.etree.ElementTree as ET

    bad, good = _trip(False), _trip(True)
    assert bad.to_geojson()["features"][0]["properties"]["feasible"] is False
    assert bad.to_geojson()["features"][0]["properties"]["reason"] == "no route"
    assert good.to_geojson()["features"][0]["properties"]["feasible"] is True
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    root = ET.fromstring(bad.to_gpx())
    assert "INFEASIBLE: no route" in root.find("g:metadata/g:desc", ns).text
    assert "INFEASIBLE" in root.find("g:trk/g:desc", ns).text
    assert "INFEASIBLE" not in ET.fromstring(good.to_gpx()).find("g:metadata/g:desc", ns).text


# ------------------------------------------------------------------------------------------------ paths
def test_check_not_input(tmp_path):
    a = tmp_path / "a.json"
    a.write_text("{}")
    with pytest.raises(ValueError, match="input"):
        check_not_input(a, None, tmp_path / "b.json", a)
    hard = tmp_path / "hard.json"
    hard.hardlink_to(a)
    with pytest.raises(ValueError, match="input"):
        check_not_input(hard, a)
    check_not_input(tmp_path / "c.json", a, None)
    check_not_input(None, a)


def test_check_output_path(tmp_path):
    with pytest.raises(ValueError, match="directory"):
        check_output_path(tmp_path)
    with pytest.raises(ValueError, match="/proc"):
        check_output_path("/proc/x")
    with pytest.raises(ValueError, match="does not exist"):
        check_output_path(tmp_path / "no" / "x")
    f = tmp_path / "f"
    f.write_text("")
    with pytest.raises(ValueError, match="not a folder"):
        check_output_path(f / "x")
    assert check_output_path(tmp_path / "ok.txt") == tmp_path / "ok.txt"


def test_atomic_write_text(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    p.chmod(0o640)
    atomic_write_text(p, "new")
    assert p.read_text() == "new" and (p.stat().st_mode & 0o777) == 0o640
    assert [x.name for x in tmp_path.iterdir()] == ["out.json"]
