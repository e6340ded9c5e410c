"""Issue 29: the vehicle library ships with VEGA (``assets/vehicles/library.json``) and works without the mirror.

- a rebuild from the mirror's sources is byte for byte the shipped file (the asset cannot drift from the builder);
- every vehicle of the shipped file is the vehicle the in-memory build gives (parameters, curves, sources);
- the wheel ships the file and its NOTICE (licences of the EPA, open-ev-data and chargeprice data);
- ``vega vehicles list / show`` and ``--vehicle NAME`` run with ``VEGA_MIRROR`` unset, an empty cache and an
  empty data folder (subprocesses: stdout is a pipe, so ``list`` prints one whole key a line).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def built(mirror):
    """The library as the builder makes it in memory from the mirror (nothing written)."""
    from vega_core.vehicles.build import build_library

    return build_library()


# ---------------------------------------------------------------------------------------------- asset = builder
def test_rebuild_from_the_mirror_is_the_shipped_library(built):
    from vega_core.vehicles.build import RUN_KEYS, library_text, shipped_form
    from vega_core.vehicles.cli import _diff
    from vega_core.vehicles.library import library_file, load_library

    shipped = load_library()
    d = _diff(shipped["presets"], shipped_form(built)["presets"])
    assert d == {"added": [], "removed": [], "changed": []}, (
        f"the shipped vehicle library differs from a rebuild: {d}; run 'vega vehicles build --out "
        f"assets/vehicles/library.json' and review the diff")
    assert shipped_form(built) == shipped
    assert library_file().read_text(encoding="utf-8") == library_text(built)  # byte for byte
    assert not set(RUN_KEYS) & set(shipped) and library_file() == REPO / "assets" / "vehicles" / "library.json"


def test_every_vehicle_is_the_in_memory_build(built):
    """Shipping the library changes no vehicle: all 152 library cars (and the 2 presets) are identical to the
    in-memory build's, parameter by parameter, curve point by curve point, source row by source row."""
    from vega_core.vehicles.library import catalog, library_entries, resolve, shipped_entries
    from vega_core.vehicles.load import load_vehicle

    mem = library_entries(built)
    entries = catalog()
    assert len(mem) == 152 and len(entries) == 154  # 136 + the BMW i3 60 Ah + 15 European presets (issue 27)
    assert [e.key for e in entries] == [e.key for e in shipped_entries()] + [e.key for e in mem]
    by_key = {e.key: e for e in entries}
    for m in mem:
        e = by_key[m.key]
        assert e.vehicle == m.vehicle, m.key  # VehicleParams: every float bit for bit, the curve included
        assert (e.name, e.make, e.model, e.variant, e.model_year, e.drivetrain, e.default) == \
            (m.name, m.make, m.model, m.variant, m.model_year, m.drivetrain, m.default)
        assert json.loads(json.dumps(e.summary())) == json.loads(json.dumps(m.summary())), m.key
        assert load_vehicle(m.key) == m.vehicle and resolve(m.name).key == m.key


# ---------------------------------------------------------------------------------------------- packaging
def test_the_wheel_ships_the_library_and_its_notice():
    spec = importlib.util.spec_from_file_location("vega_setup", REPO / "setup.py")
    setup = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(setup)  # its helpers only
    files = {p.as_posix() for p in setup.asset_files()}
    assert {"vehicles/library.json", "vehicles/NOTICE.md"} <= files
    patterns = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["*"]
    assert {"*.json", "*.md"} <= set(patterns)
    notice = (REPO / "assets" / "vehicles" / "NOTICE.md").read_text(encoding="utf-8")
    for must in ("public domain", "CDLA-Permissive-2.0", "2.1. A Data Recipient may share Data",  # the CDLA text
                 "MIT", "Copyright (c) 2019 Niklas Hösl", "The above copyright notice and this permission notice",
                 "open-ev-data/open-ev-data-dataset@8edb266d", "chargeprice/open-ev-data@e495ff9f"):
        assert must in notice, must


# ---------------------------------------------------------------------------------------------- without the mirror
def _env(tmp_path: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("VEGA_MIRROR", "VEGA_DATA")}
    env.update(VEGA_CACHE=str(tmp_path / "cache"), VEGA_DATA=str(tmp_path / "data"), COLUMNS="40")
    return env


def _vega(tmp_path: Path, *argv: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vega_core.cli", *argv], capture_output=True, text=True,
                          env=env or _env(tmp_path), cwd=tmp_path, timeout=300)


def test_vehicle_commands_without_the_mirror(tmp_path):
    from vega_core.vehicles.library import catalog

    keys = [e.key for e in catalog()]
    r = _vega(tmp_path, "vehicles", "list")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split()[:3] == ["key", "year", "drive"]
    # piped: one row per vehicle, each starting with its whole key (never "model3-p / ino"), even at COLUMNS=40
    assert [ln.split()[0] for ln in lines[1:]] == keys and len(lines) == len(keys) + 1
    assert all(len(ln.split()) >= 11 for ln in lines[1:])
    r = _vega(tmp_path, "vehicles", "show", "ioniq 5", "--json")
    assert r.returncode == 0, r.stderr
    show = json.loads(r.stdout)
    assert show["key"] == "hyundai-ioniq-5-long-range-rwd-2022" and show["B_kwh"] == 72.6
    assert {"vehicles-epa", "charging-chargeprice"} <= {s.get("source") for s in show["sources"]}
    r = _vega(tmp_path, "vehicles", "list", "--search", "BMW i3")
    assert r.returncode == 0 and [ln.split()[0] for ln in r.stdout.splitlines()[1:]] == ["bmw-i3s-120-ah-2020",
                                                                                         "bmw-i3-60-ah-2015"]
    code = ("from vega_core.vehicles.load import load_vehicle; from vega_core.rl.conditions import "
            "training_vehicles; print(load_vehicle('BMW i3').name); print(len(training_vehicles('library:24')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(tmp_path),
                       cwd=tmp_path, timeout=300)
    assert r.returncode == 0 and r.stdout.split("\n")[:2] == ["BMW i3 60 Ah (2015)", "24"], r.stderr
    # nothing was fetched or built: no source file, no vehicle cache
    assert not [p for p in (tmp_path / "data").rglob("*") if p.is_file()]
    assert not (tmp_path / "cache" / "vehicles").exists()
    # rebuilding needs the sources: a clear error that says so
    r = _vega(tmp_path, "vehicles", "build")
    assert r.returncode == 2 and "mirror-only" in r.stderr and "VEGA_MIRROR" in r.stderr


def test_plan_with_a_library_car_without_the_mirror(graph_fr_tesla, tmp_path):
    """``vega plan --vehicle "ioniq 5"`` with the mirror unset and an empty data folder: only the graph (built
    into the cache beforehand) comes from the sources. (On the Tesla list: the IRVE file of the default graph is
    identified by the sha256 of the local copy, so its graph needs that file in the data folder.)"""
    env = {**_env(tmp_path), "VEGA_CACHE": os.environ["VEGA_CACHE"]}
    r = _vega(tmp_path, "plan", "--region", "fr", "--chargers", "tesla", "--from", "Paris", "--to", "Lyon",
              "--vehicle", "ioniq 5", "--json", env=env)
    assert r.returncode == 0, r.stderr
    trip = json.loads(r.stdout)
    assert trip["feasible"] and trip["vehicle"]["name"] == "Hyundai Ioniq 5 Long Range RWD (2022)"
    assert not [p for p in (tmp_path / "data").rglob("*") if p.is_file()]


def test_build_compares_and_writes_only_to_out(built, monkeypatch, tmp_path, capsys):
    import copy

    from vega_core.cli import main
    from vega_core.vehicles import build
    from vega_core.vehicles.library import library_file

    before = library_file().stat().st_mtime_ns
    assert main(["vehicles", "build"]) == 0
    out = capsys.readouterr().out
    assert "152 presets" in out and "identical to the shipped library" in out
    changed = copy.deepcopy(built)
    changed["presets"][3]["vehicle"]["m_kg"] += 1.0
    monkeypatch.setattr(build, "build_library", lambda: changed)
    assert main(["vehicles", "build"]) == 0
    out = capsys.readouterr().out
    key = changed["presets"][3]["key"]
    assert f"differs from the shipped library ({library_file()}): 1 changed ({key})" in out
    assert "nothing written: pass --out FILE" in out
    assert main(["vehicles", "build", "--out", str(tmp_path / "lib.json")]) == 0
    assert (tmp_path / "lib.json").read_text(encoding="utf-8") == build.library_text(changed)
    assert library_file().stat().st_mtime_ns == before  # the shipped asset is never touched without --out
