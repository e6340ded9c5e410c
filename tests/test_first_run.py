"""Issue 29: a first run that says what it does (kernel compile), `vega warmup`, and honest infeasible output."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from vega_core.planners.warmup import COLD_NOTE, CompileTimer, cold_kernels, is_cached, kernel_dispatchers

TRIP = ["plan", "--region", "fr", "--from", "Paris", "--to", "Toulouse"]


def _vega(args, numba_dir, **env):
    e = dict(os.environ, NUMBA_CACHE_DIR=str(numba_dir), **env)
    return subprocess.run([sys.executable, "-m", "vega_core.cli", *args], env=e, capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def fr_graph_cached(graph_fr):
    """The French graph in the session cache (the subprocesses read it)."""
    return graph_fr


def test_kernel_dispatchers_found_and_cache_index_read():
    from vega_core.planners import kernels  # noqa: F401  (loads the A* kernels)

    names = {d.py_func.__name__ for d in kernel_dispatchers(["vega_core.planners.kernels"])}
    assert {"dijkstra_kernel", "astar_kernel"} <= names
    for d in kernel_dispatchers(["vega_core.planners.kernels"]):
        assert isinstance(is_cached(d), bool)  # reads the index, never compiles
    assert isinstance(cold_kernels(["dijkstra"]), list)


def test_first_plan_says_it_compiles_then_not(tmp_path, fr_graph_cached):
    """A fresh numba cache: the first `vega plan` prints the one-line note and how long compiling took; the
    second run (kernels cached) prints neither."""
    nb = tmp_path / "numba"
    r1 = _vega([*TRIP, "--planner", "dijkstra"], nb)
    assert r1.returncode == 0, r1.stderr
    assert COLD_NOTE in r1.stderr
    assert "compiling kernels, first run only" in r1.stdout
    assert any(nb.rglob("*.nbi")), "numba wrote no cache index"
    r2 = _vega([*TRIP, "--planner", "dijkstra"], nb)
    assert r2.returncode == 0, r2.stderr
    assert COLD_NOTE not in r2.stderr
    assert "compiling kernels" not in r2.stdout
    # same plan either way
    assert r1.stdout.splitlines()[1].split("; planned")[0] == r2.stdout.splitlines()[1].split("; planned")[0]


def test_warmup_caches_the_planner_kernels(tmp_path):
    """`vega warmup --planners dijkstra` in a fresh numba cache leaves none of that planner's kernels cold."""
    nb = tmp_path / "numba"
    r = _vega(["warmup", "--planners", "dijkstra", "--quiet"], nb)
    assert r.returncode == 0, r.stderr
    assert "kernels cached" in r.stdout
    code = ("from vega_core.planners.warmup import cold_kernels\n"
            "import vega_core.planners.dijkstra_greedy\n"
            "print('COLD', [k for k in cold_kernels(['dijkstra']) if 'dijkstra' in k or 'kernels.' in k])")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_CACHE_DIR=str(nb)),
                         capture_output=True, text=True, check=True).stdout
    cold = eval(out.split("COLD", 1)[1])  # noqa: S307  (our own printed list)
    assert "vega_core.planners.kernels.dijkstra_kernel" not in cold


def test_compile_timer_counts_compiles_only():
    from numba import njit

    @njit(cache=False)
    def f(x):
        return x * 2.0 + 1.0

    with CompileTimer() as ct:
        f(1.0)
    first = ct.seconds
    with CompileTimer() as ct2:
        f(2.0)
    assert first > 0.0
    assert ct2.seconds == 0.0


def test_infeasible_summary_does_not_read_like_a_plan(fr_graph_cached, capsys):
    from vega_core.cli import main

    rc = main([*TRIP, "--soc", "12", "--cap", "15"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "INFEASIBLE" in out and "no plan reaches the goal" in out
    assert "km, driving" not in out and "stops (avg" not in out and "charge at" not in out
