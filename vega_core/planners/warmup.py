"""The planners' compiled kernels: compile them once ahead of the first trip, and say so when a run must.

Every search loop of VEGA is a numba kernel (``@njit(cache=True)``). numba compiles a kernel the first time it
runs and keeps the machine code in its on-disk cache: beside the module in ``__pycache__`` where that folder is
writable (an editable checkout, a wheel in a virtual environment), else in the user's cache directory
(``NUMBA_CACHE_DIR`` overrides both). From then on a new process loads it in milliseconds. The first compile
of every planner takes 20-60 s on a 2-core machine, most of it for the exact label search.

- :func:`warm_up` (``vega warmup``; ``scripts/setup`` runs it) plans small synthetic trips with every planner,
  so each kernel is compiled with the argument types a real trip gives it and cached before a user's first trip.
- :func:`cold_kernels` lists the loaded kernels that have nothing in the cache yet (no compiling: it reads the
  cache index): what ``vega warmup`` left out.
- :class:`CompileTimer` prints one line when a compile starts (``vega plan`` then says "compiling planner
  kernels (first run only)" instead of going silent) and measures the seconds spent compiling, so a reported
  planning time can say how much of it was the one-time compile.
"""

from __future__ import annotations

import importlib
import sys
import threading
import time
from collections.abc import Iterable

#: the planners :func:`warm_up` compiles by default (all that ``vega plan`` and the explorer offer)
WARM_PLANNERS = ("astar", "optimal", "dijkstra", "vega")
#: the line ``vega plan`` prints (stderr) when a planner's kernels are not cached yet
COLD_NOTE = "compiling planner kernels (first run only; 'vega warmup' does it ahead) ..."


def kernel_dispatchers(modules: Iterable[str] | None = None) -> list:
    """The numba kernels (cached dispatchers) defined in the loaded ``vega_core`` modules, or in ``modules``
    (imported if needed)."""
    from numba.core.dispatcher import Dispatcher

    if modules is not None:
        mods = [importlib.import_module(m) for m in modules]
    else:
        mods = [m for name, m in list(sys.modules.items()) if name.startswith("vega_core") and m is not None]
    seen, out = set(), []
    for mod in mods:
        for obj in list(vars(mod).values()):
            if (isinstance(obj, Dispatcher) and id(obj) not in seen and getattr(obj, "_cache", None) is not None
                    and obj.py_func.__module__ == mod.__name__):
                seen.add(id(obj))
                out.append(obj)
    return out


def is_cached(dispatcher) -> bool:
    """Whether numba's on-disk cache holds a fresh compile of this kernel (any signature). Reads the cache
    index only; a kernel without ``cache=True`` counts as not cached."""
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not hasattr(cache, "_cache_file"):
        return False
    try:
        return bool(cache._cache_file._load_index())
    except Exception:  # an unreadable index: numba recompiles, so it is cold
        return False


def cold_kernels(planners: Iterable[str] = WARM_PLANNERS) -> list[str]:
    """Names (``module.function``) of the kernels these planners load that are not compiled in the cache yet.

    Imports the planners' modules (not their kernels' machine code) and reads numba's cache index."""
    from vega_core.planners.registry import get_planner

    for name in planners:
        get_planner(name)  # imports the module that registers it, and so its kernels' modules
    return [f"{d.py_func.__module__}.{d.py_func.__qualname__}" for d in kernel_dispatchers() if not is_cached(d)]


class CompileTimer:
    """Seconds numba spent compiling while active (outermost compiles only: nested ones are inside them), and
    a one-line ``note`` printed to stderr when the first compile starts (so a long first run is not silent).

    >>> with CompileTimer(note=COLD_NOTE) as ct:   # doctest: +SKIP
    ...     trip = plan(...)
    >>> ct.seconds                                 # doctest: +SKIP
    """

    def __init__(self, note: str | None = None) -> None:
        self.note = note
        self.noted = False
        self.seconds = 0.0
        self._depth = 0
        self._t0 = 0.0
        self._lock = threading.Lock()
        self._listener = None

    def __enter__(self) -> CompileTimer:
        from numba.core import event

        timer = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                with timer._lock:
                    if timer._depth == 0:
                        if timer.note and not timer.noted:
                            print(timer.note, file=sys.stderr, flush=True)
                            timer.noted = True
                        timer._t0 = time.perf_counter()
                    timer._depth += 1

            def on_end(self, ev):
                with timer._lock:
                    timer._depth -= 1
                    if timer._depth == 0:
                        timer.seconds += time.perf_counter() - timer._t0

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)


def warm_up(planners: Iterable[str] = WARM_PLANNERS, progress: bool = True) -> dict:
    """Compile and cache every kernel of ``planners`` by planning small synthetic trips with each.

    The trips run on a random 60-node graph with the shipped defaults (terrain off: the synthetic graph has no
    elevation), with a low start and cap so that trips charge (the charging and the policy's repair paths run
    too), with a start too low to reach any charger (the infeasible path), and once with the paper's binned
    search (``vega plan --soc-bin``, the behaviour-cloning teacher).
    Returns ``{"seconds": wall s, "compile_s": s spent compiling, "kernels": n cached, "cold_after": [...]}``.
    """
    from vega_core.planners.api import plan
    from vega_core.planners.astar import SearchConfig, plan_search
    from vega_core.planners.options import PlanOptions
    from vega_core.planners.synthetic import random_graph

    planners = tuple(planners)
    t0 = time.perf_counter()
    graph = random_graph(n_nodes=60, seed=29, n_chargers=14, span_deg=4.0)
    vehicle = None  # the default car (every planner loads it)
    opts = [PlanOptions(terrain=False), PlanOptions(terrain=False, initial_soc_pct=30.0, charge_cap_pct=60.0)]
    far = (0, int(max(range(graph.n_nodes), key=lambda j: (graph.lat_deg[j] - graph.lat_deg[0]) ** 2
                      + (graph.lon_deg[j] - graph.lon_deg[0]) ** 2)))
    pairs = [far, (far[1], far[0]), (3, 40)]
    with CompileTimer() as ct:
        for name in planners:
            t = time.perf_counter()
            for o in opts:
                for a, b in pairs:
                    if a != b:
                        plan(graph, a, b, name, vehicle, o)
            if name in ("astar", "optimal"):
                plan(graph, far[0], far[1], name, vehicle, PlanOptions(terrain=False, initial_soc_pct=1.0,
                                                                      reserve_pct=0.5, charge_cap_pct=2.0))
                plan_search(graph, far[0], far[1], vehicle, opts[0], SearchConfig(method="binned"), planner=name)
            if progress:
                print(f"  {name}: ready in {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    cold = cold_kernels(planners)
    return {"seconds": time.perf_counter() - t0, "compile_s": ct.seconds,
            "kernels": len(kernel_dispatchers()) - len(cold), "cold_after": cold}
