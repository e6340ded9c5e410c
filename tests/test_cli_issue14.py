"""Issue 14 (a new user's fresh machine): the shipped assets through one accessor (also from an installed
package), light CLI start, help texts, ``vega pino train`` without the real logs, the busy-port notice, exports
that say what they wrote, and tour outputs kept out of git."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vega_core.cli import build_parser, main

REPO = Path(__file__).resolve().parent.parent


def _subparser(*names):
    p = build_parser()
    for n in names:
        p = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction").choices[n]
    return p


# ---------------------------------------------------------------------------------------------- assets
def test_every_asset_lookup_goes_through_the_accessor():
    from vega_core.energy import physics
    from vega_core.paths import ASSETS_DIR, asset, assets_dir
    from vega_core.rl import DEFAULT_POLICY

    assert assets_dir() == ASSETS_DIR == REPO / "assets"  # a checkout / editable install reads assets/ in place
    for rel in ("road_speeds.json", "vehicles.json", "paper_results.json", "pino/pino_operator.pt",
                "policy/vega_policy.pt"):
        assert asset(rel).is_file(), rel
    assert physics.PRESETS_FILE == asset("vehicles.json") and DEFAULT_POLICY == asset("policy/vega_policy.pt")
    # no module finds assets relative to its own file any more
    offenders = [str(p.relative_to(REPO)) for d in ("vega_core", "vega_viz") for p in (REPO / d).rglob("*.py")
                 if any(s in p.read_text(encoding="utf-8") for s in ('/ "assets"', "parents[2]", "REPO_ROOT /"))
                 and p.name != "paths.py"]
    assert offenders == []


def test_installed_package_reads_its_own_assets(tmp_path):
    """An installed VEGA (no checkout) finds ``vega_core/assets`` with importlib.resources."""
    pkg = tmp_path / "site" / "vega_core"
    (pkg / "assets").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    shutil.copy(REPO / "vega_core" / "paths.py", pkg / "paths.py")
    (pkg / "assets" / "road_speeds.json").write_text("{}")
    code = ("from vega_core.paths import assets_dir, asset; print(assets_dir()); "
            "print(asset('road_speeds.json').is_file())")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(tmp_path / "site")}).stdout.split()
    assert out == [str(pkg / "assets"), "True"]


def test_the_wheel_ships_the_runtime_assets():
    spec = importlib.util.spec_from_file_location("vega_setup", REPO / "setup.py")
    setup = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(setup)  # its helpers only: setup() runs under setuptools alone
    files = {str(p) for p in setup.asset_files()}
    assert {"road_speeds.json", "vehicles.json", "paper_results.json", "pino/pino_operator.pt",
            "policy/vega_policy.pt", "policy/vega_policy.json"} <= files
    assert not any(f.startswith("screenshots") for f in files)


def test_plan_astar_does_not_import_torch(graph_fr):
    code = ("import sys; from vega_core.cli import main\n"
            "assert main(['plan', '--region', 'fr', '--from', 'Paris', '--to', 'Toulouse', '--planner', 'astar']) == 0\n"
            "assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, cwd=REPO)


# ---------------------------------------------------------------------------------------------- help texts
def test_help_texts():
    from vega_core import REGION_NAMES
    from vega_core.graph.build import REGIONS

    assert all(r in REGION_NAMES for r in REGIONS)
    for cmd in (("plan",), ("batch",), ("data", "build"), ("data", "info"), ("serve",)):
        region = next(a for a in _subparser(*cmd)._actions if a.dest == "region")
        assert "jp-mlit" in region.help, cmd
    assert "(default )" not in _subparser("train").format_help()
    for cmd in (("pino", "convergence"), ("pino", "train"), ("pino", "baseline")):
        undocumented = [a.dest for a in _subparser(*cmd)._actions if not a.help]
        assert undocumented == [], cmd
    assert "``" not in _subparser("data").format_help()
    bench = _subparser("bench").format_help()
    assert "all registered" not in bench and "astar, optimal, dijkstra, vega" in " ".join(bench.split())


def test_data_sources_table_shows_size_and_checksum(capsys):
    assert main(["data", "sources"]) == 0
    out = capsys.readouterr().out
    assert "size, sha256" in out and "823d9841" in out  # tm-core's sha256, as the README says


# ---------------------------------------------------------------------------------------------- defects
def test_pino_train_without_the_real_logs_fails_loudly(monkeypatch, capsys, tmp_path):
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))  # nothing fetched before, and no network here
    assert main(["pino", "train", "--tiny", "--out", str(tmp_path / "op.pt")]) == 2
    err = capsys.readouterr().err
    assert "VEGA_MIRROR" in err and "--synthetic-only" in err and not (tmp_path / "op.pt").exists()


def test_pino_train_api_warns_when_synthetic_only(monkeypatch, tmp_path):
    pytest.importorskip("torch")
    from vega_core.pino.train import TrainConfig, train

    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))  # nothing fetched before, and no network here
    with pytest.warns(UserWarning, match="SYNTHETIC drives only"):
        train(TrainConfig.tiny(steps=2, n_synthetic=8, n_val=4), progress=False)


def test_busy_port_is_announced():
    import socket

    viser = pytest.importorskip("viser")
    from vega_viz.cli import port_notice

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        srv = viser.ViserServer(host="127.0.0.1", port=busy, verbose=False)
        try:
            actual = srv.get_port()
        finally:
            srv.stop()
    assert actual != busy
    assert port_notice(busy, actual) == f"port {busy} is in use: serving on port {actual} instead"
    assert port_notice(8080, 8080) is None and port_notice(0, 43210) is None


def test_exports_say_what_they_wrote(graph_fr, tmp_path, capsys):
    gj, gpx = tmp_path / "t.geojson", tmp_path / "t.gpx"
    assert main(["plan", "--region", "fr", "--from", "Paris", "--to", "Toulouse", "--json", "--geojson", str(gj),
                 "--gpx", str(gpx)]) == 0
    cap = capsys.readouterr()
    assert f"wrote {gj} (GeoJSON" in cap.err and f"wrote {gpx} (GPX" in cap.err
    assert cap.out.lstrip().startswith("{")  # stdout stays the strict JSON trip


def test_bench_writes_to_the_user_cache_by_default(monkeypatch, tmp_path):
    from vega_core.planners.bench import BenchConfig

    monkeypatch.setenv("VEGA_CACHE", str(tmp_path))
    assert BenchConfig().out_dir == tmp_path / "runs" / "bench"


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(), reason="needs the git checkout")
def test_tour_outputs_are_ignored_by_git():
    names = ["trip.geojson", "trip.gpx", "my_car.json", "pino.rrd", "pino.svg", "my_policy.pt", "quick.pt",
             "results.parquet", "results.csv", "pairs.jsonl", "curve.png", "my_table.md"]
    r = subprocess.run(["git", "check-ignore", *names], cwd=REPO, capture_output=True, text=True)
    assert sorted(r.stdout.split()) == sorted(names)
    r = subprocess.run(["git", "check-ignore", "assets/vehicles.json", "benchmarks/results/planners.json", "README.md",
                        "DEVELOPERS.md"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.stdout == ""


def test_a_stale_build_tree_does_not_leak_into_the_wheel(tmp_path):
    """Issue 29: a ``build/lib`` left by an earlier build put files deleted since into the next wheel."""
    import zipfile

    src = tmp_path / "src"
    for name in ("vega_core", "vega_viz", "assets"):
        shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]", "screenshots"))
    for name in ("setup.py", "pyproject.toml", "README.md", "LICENSE", "MANIFEST.in"):
        shutil.copy(REPO / name, src / name)
    stale = src / "build" / "lib" / "vega_core"
    (stale / "assets").mkdir(parents=True)
    (stale / "deleted_module.py").write_text("raise RuntimeError('stale')\n")
    (stale / "assets" / "deleted_asset.json").write_text("{}")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
                        str(tmp_path / "dist"), str(src)], capture_output=True, text=True, cwd=src)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("vega-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "vega_core/cli.py" in names and "vega_core/assets/road_speeds.json" in names
    assert not any("deleted_" in n for n in names)
