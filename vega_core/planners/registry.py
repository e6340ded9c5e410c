"""Planner registry: every planner (exact searches, greedy baseline, learned policy) under one name.

A planner is a callable ``fn(graph, start_node, goal_node, vehicle, options) -> Trip``. Register with::

    @register_planner("astar", "energy-aware A* over (node, SoC bin), the paper's teacher")
    def plan_astar(graph, start, goal, vehicle, options): ...

The CLI (``vega plan --planner NAME``), ``vega bench`` and the explorer app list planners from here.
Modules that define planners are imported lazily by :func:`available_planners`.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from dataclasses import dataclass

#: modules whose import registers planners (a missing module is skipped: e.g. no trained policy yet)
PLANNER_MODULES = ("vega_core.planners.astar", "vega_core.planners.dijkstra_greedy", "vega_core.rl.policy_planner")


@dataclass(frozen=True)
class PlannerInfo:
    name: str
    description: str
    fn: Callable


_REGISTRY: dict[str, PlannerInfo] = {}


def register_planner(name: str, description: str):
    """Register ``fn``; the registry calls it on the graph and vehicle the options ask for
    (:func:`vega_core.planners.simulate.conditions`: the flat view when ``options.terrain`` is off, the
    auxiliary power at ``options.ambient_c``, only the charging sites passing the charger filters), so every
    planner honours terrain, temperature and the charger filters alike; an infeasible trip on a filtered graph
    says what the filters left (:func:`vega_core.planners.charger_filter.infeasible_note`)."""
    def deco(fn):
        @functools.wraps(fn)
        def run(graph, start, goal, vehicle, options, **kw):
            from vega_core.planners.simulate import conditions

            graph, vehicle = conditions(graph, vehicle or _default_vehicle(), options)
            trip = fn(graph, start, goal, vehicle, options, **kw)
            if not getattr(trip, "feasible", True) and "charger_filter" in graph.meta:
                from vega_core.planners.charger_filter import infeasible_note

                trip.reason = infeasible_note(graph, trip.reason)
            return trip

        _REGISTRY[name] = PlannerInfo(name, description, run)
        return fn

    return deco


def _default_vehicle():
    from vega_core.vehicles.load import load_vehicle

    return load_vehicle()


def available_planners() -> dict[str, PlannerInfo]:
    """All registered planners, importing the planner modules on first use."""
    for mod in PLANNER_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
    return dict(_REGISTRY)


def get_planner(name: str) -> PlannerInfo:
    planners = available_planners()
    if name not in planners:
        raise ValueError(f"unknown planner {name!r}: choose from {', '.join(planners) or '(none)'}")
    return planners[name]
