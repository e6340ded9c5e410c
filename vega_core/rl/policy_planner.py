"""The ``vega`` planners: greedy roll-out of the trained policy (argmax over masked logits) on any region.

- ``vega``: the shipped policy (``assets/policy/vega_policy.pt``, or ``$VEGA_POLICY``) in the action set it
  was trained with, plus the deployment-time guards ``feasibility_mask`` (moves that would end at or below
  the reserve are dropped) and ``topup_guard_pct`` (:data:`TOPUP_GUARD_PCT`: no new charging stop while the SoC
  is at or above 25 %, 50 % before issue 15). The loop guard ``loop_guard="visited"`` (only the least-visited
  candidates stay) is available in :func:`rollout` but off: with the network ranking it lowered success (29-30/31
  vs 31/31 tuning pairs); ``vega`` uses ``"repeat"`` (:data:`LOOP_GUARD`, issue 15): the same rule only at a node
  reached 3 times.
  Issue 15 tuning set (US seed 7, 30 pairs, three library cars that are not benchmark cars: Rivian R1T, Kia EV6
  LR RWD, VW ID.4 Pro RWD 2024; 90 trips, all arrive with every setting): the top-up threshold 50 / 40 / 35 / 30 /
  25 / 20 / 15 % / off gives a mean trip time of 22.27 / 22.14 / 22.07 / 22.05 / 22.04 / 22.05 / 22.00 / 22.52 h;
  25 % is the middle of the flat part. Session-length margins 20 / 30 % instead of 10 % were slower (+0.2-0.6 %).
  Issue 6: ``macro_guard="need-progress"`` (:data:`MACRO_GUARD`; while the SoC already reaches the nearest
  charger ahead or the goal, the drive-to-charger macro only targets chargers closer to the goal in network
  time, so it cannot hop backwards from charger to charger) and ``topup_need`` (:data:`TOPUP_NEED`; the
  top-up guard lets a stop start when the SoC does not reach the nearest charger ahead).
  Issue 6, third round: ``charge_exit_margin_pct`` (:data:`CHARGE_EXIT_MARGIN_PCT`; a session ends once the
  SoC covers the next leg, i.e. the goal when it fits under the cap, else the nearest charger ahead, plus the
  margin: the trained policy charges to ~80 % and arrives at the next charger with 25-35 % unused).
  Fourth round: ``strand_guard`` (:data:`STRAND_GUARD`; while the SoC does not reach the nearest charger ahead,
  away from a charger only the drive-to-charger macro is allowed).
  Issue 15, the stop schedule (:data:`CHARGE_SCHEDULE`): the policy chooses the road path and where about to
  charge; :func:`vega_core.planners.repair.repair` then gives that path the fastest stops (an exact sweep
  over the chargers on it, departure SoCs 0.25 % apart), re-routes the fastest roads between consecutive stops
  and schedules again while that shortens the trip (:data:`~vega_core.planners.repair.SHORTCUT_ROUNDS`).
  The schedule is kept when it is faster than the policy's own stops, or when the policy did not arrive (its
  path is then cut where it came closest to the goal and completed by the fastest roads from there: a depletion
  the schedule can avoid is no failure). Later rounds also skip stops off the best corridor (``DROP_TRIES``).
  Third session: the repair also changes the roads (the fastest roads one charge covers between stops), tries
  other corridors where the policy's drives more than 2 % longer than the fastest roads (the time-to-goal of the
  roll-out gives that figure), and replaces a path with no schedule by the path of the highest charge, so that
  ``vega`` arrives wherever a plan exists (the steps: :func:`~vega_core.planners.repair.repair`).
  The trip's ``options["stops_from"]`` says which stops were kept (``"schedule"`` or ``"policy"``),
  ``options["corridor"]`` where the kept road path came from, and ``options["policy_outcome"]`` how the policy's
  own roll-out ended. Tuning set (above): mean trip time 22.04 h without, 21.43 h with the schedule (one round:
  21.43 h, none: 21.54 h), 21.37 h with the skipped stops, 21.30 h with the third session's moves; all 90 trips
  arrive either way.
- ``vega-norepair``: ``vega`` without the stop schedule (the policy's own stops, the guards only).
- ``vega-noexit``: ``vega-norepair`` without the session-length guard (the policy decides when to leave).
- ``vega-noprogress``: ``vega-noexit`` without the two issue-6 macro / top-up guards (for comparison).
- ``vega-raw``: the same policy without the deployment guards (charge / padding masks only).
- ``vega-paper``: the paper-faithful action set (haversine ranking, no macro) and no guards, with
  ``assets/policy/vega_policy_paper.pt`` (or ``$VEGA_PAPER_POLICY``), trained with ``--action-set paper``;
  ``vega-paper-guarded``: the same with the loop guard and the feasibility mask.

The episode ends as in the MDP (``D_t < 5 km``); the last few km to the goal node are then driven on the
time-shortest path (scipy Dijkstra, bounded) so the :class:`~vega_core.planners.trip.Trip` ends at the goal.
SoC along the trip is simulated with the shared energy model; a trip that depletes or times out is returned
with ``feasible=False`` and the reason.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

from vega_core.planners.registry import register_planner
from vega_core.planners.repair import repair
from vega_core.planners.road_paths import fastest_path
from vega_core.planners.simulate import CHARGE, build_trip, charging_table, edge_model, point_text
from vega_core.planners.trip import PlanOptions, Trip
from vega_core.rl import DEFAULT_POLICY, PAPER_POLICY
from vega_core.rl.env import EVRoutingEnv, env_kwargs
from vega_core.rl.features import GraphTables, normalise, vehicle_features
from vega_core.rl.stations_view import FoldedStations, fold_stations

TOPUP_GUARD_PCT = 25.0  #: ``vega``: no new charging stop at or above this SoC unless needed (issue 15 tuning set, see below)
TOPUP_NEED = True  #: ``vega``: the top-up guard lets a stop start when the SoC does not reach the next charger
MACRO_GUARD = "need-progress"  #: ``vega``: macro only forward while the SoC covers the next leg (issue 6)
CHARGE_EXIT_MARGIN_PCT = 10.0  #: ``vega``: leave a charger once the SoC covers the next leg + this (tuning sets 7 / 123)
STRAND_GUARD = True  #: ``vega``: go to a charger when the SoC does not reach the next charger ahead (issue 6)
#: ``vega``: the least-visited rule at a node reached 3 times (issue 15: the library-car policy swapped two nodes
#: until N_max on one tuning pair, seed 7 pair 25, for all three tuning cars)
LOOP_GUARD = "repeat"
#: ``vega``: the policy's road path gets the fastest stops on it, then the fastest roads between those stops
#: (:func:`vega_core.planners.repair.repair`; issue 15 tuning set: 22.04 -> 21.43 h mean trip time)
CHARGE_SCHEDULE = True
_TABLES: dict[tuple, GraphTables] = {}
_ACTORS: dict[str, tuple] = {}


def policy_path() -> Path:
    """The policy used by the planner: ``$VEGA_POLICY`` or ``assets/policy/vega_policy.pt``."""
    return Path(os.environ.get("VEGA_POLICY") or DEFAULT_POLICY)


def get_tables(graph, vehicle) -> GraphTables:
    """Per-(graph, vehicle) tables, cached for the process; another car on a graph already seen shares its
    topology tables (:meth:`GraphTables.for_vehicle`, the chain contraction included)."""
    key = (id(graph), graph.n_nodes, graph.n_edges, vehicle)
    if key not in _TABLES:
        same = [t for k, t in _TABLES.items() if k[:3] == key[:3]]
        if len(_TABLES) > 4:
            _TABLES.clear()
        _TABLES[key] = same[-1].for_vehicle(graph, vehicle) if same else GraphTables.build(graph, vehicle)
    return _TABLES[key]


def get_actor(path: str | Path | None = None):
    """``(NumpyActor, meta)`` of a checkpoint, cached (torch is imported only here)."""
    from vega_core.rl.policy import MaskedPolicy, NumpyActor

    p = str(path or policy_path())
    if p not in _ACTORS:
        pol, meta = MaskedPolicy.load(p)
        _ACTORS[p] = (NumpyActor(pol), meta)
    return _ACTORS[p]


def rollout(graph, start: int, goal: int, vehicle, options: PlanOptions, *, loop_guard: str = "none",
            feasibility_mask: bool = True, topup_guard_pct: float | None = TOPUP_GUARD_PCT,
            policy: str | Path | None = None, nmax_factor: float | None = None, action_set: str | None = None,
            macro_guard: str = "none", topup_need: bool = False, charge_exit_margin_pct: float | None = None,
            strand_guard: bool = False, charge_schedule: bool = False, name: str = "vega") -> Trip:
    """Greedy policy roll-out from ``start`` to ``goal``; returns a :class:`Trip` (``planning_s`` = wall time).

    ``action_set`` and ``nmax_factor`` default to the values the policy was trained with (checkpoint meta).
    """
    t0 = time.perf_counter()
    actor, meta = get_actor(policy)
    targs = meta.get("args", {})
    action_set = action_set or targs.get("action_set", "paper")
    nmax_factor = nmax_factor or float(targs.get("nmax_factor", 3.0))
    fold = folded_view(graph, vehicle, options)
    if not fold.identity and (graph.is_site_node[start] or graph.is_site_node[goal]):
        fold = FoldedStations.unfolded(graph)  # a trip from or to a station itself: the real graph
    fg = fold.graph
    fstart, fgoal = fold.folded_node(start), fold.folded_node(goal)
    tables = get_tables(fg, vehicle)
    em = edge_model(graph, vehicle)
    legs = None if fold.identity else fold.leg_tables(em.energy_kwh, em.time_h)
    kw = env_kwargs(action_set)  # the issue-6 guards act with the network ranking only
    observation = targs.get("observation", "table2")
    kw["observation"] = observation
    if observation == "vehicle":
        kw["vehicle_obs"] = vehicle_features(vehicle)
    env = EVRoutingEnv(tables, options=options, nmax_factor=nmax_factor, loop_guard=loop_guard,
                       feasibility_mask=feasibility_mask, topup_guard_pct=topup_guard_pct, record=True,
                       macro_guard=macro_guard, topup_need=topup_need and kw["ranking"] == "network",
                       charge_exit_margin_pct=charge_exit_margin_pct if kw["ranking"] == "network" else None,
                       strand_guard=strand_guard and kw["ranking"] == "network" and kw["charge_macro"],
                       site_charging=charging_table(fg, vehicle, options), site_legs=legs, **kw)
    obs, _ = env.reset(options={"start": fstart, "goal": fgoal, "soc": options.initial_soc_pct})
    reason = ""
    outcome = "arrived"  # how the policy's own roll-out ends: "arrived", "depleted" or "stopped" (out of decisions)
    arrived = env.d_t < 5.0
    while not arrived:
        a = actor.act(normalise(obs), env.action_masks())
        obs, _, term, trunc, info = env.step(a)
        if info["arrived"]:
            arrived = True
        elif info["depleted"]:
            outcome = "depleted"
            floor = (f"reserve {options.reserve_pct:g} %" if env.reserve_pct <= options.reserve_pct + 1e-9 else
                     f"its floor {env.reserve_pct:.1f} %: the {options.reserve_pct:g} % reserve plus the longest station "
                     f"access leg, so that any stop still reaches its station")
            reason = (f"the learned policy ran the battery down to {env.soc:.1f} % ({floor}) "
                      f"{point_text(fg, env.node)}, {env.d_t:.0f} km from the goal: 'optimal' finds a plan "
                      f"where one exists, or start with more charge")
            break
        elif trunc:
            outcome = "stopped"
            reason = (f"the learned policy used its {env.n_max} decisions and stopped {env.d_t:.0f} km from the goal "
                      f"({point_text(fg, env.node)}): use 'optimal' or 'astar' for this trip")
            break
    actions = [CHARGE if r.action == "charge" else int(r.edge) for r in env.history]
    policy_h = env.time_h
    if arrived and env.node != fgoal:
        tail = fastest_path(fg, tables.edge_time_h, env.node, fgoal)
        if tail is None:
            arrived, reason = False, "the goal cannot be reached by road from where the learned policy arrived"
        else:
            actions += tail
            policy_h += float(tables.edge_time_h[tail].sum())
    actions = fold.unfold(actions, fstart, CHARGE)
    extra = {"loop_guard": loop_guard, "feasibility_mask": feasibility_mask, "action_set": action_set,
             "topup_guard_pct": topup_guard_pct, "macro_guard": macro_guard, "topup_need": topup_need,
             "charge_exit_margin_pct": charge_exit_margin_pct, "strand_guard": strand_guard,
             "charge_schedule": charge_schedule, "policy": str(policy or policy_path()), "decisions": env.t,
             "stations_folded": not fold.identity, "policy_outcome": outcome, "stops_from": "policy", "corridor": "policy"}
    trip = None
    if charge_schedule:
        # the fastest stops on the policy's road path, then on the fastest roads between them (repair.repair);
        # kept when faster than the policy's own stops, or when the policy itself did not arrive
        fast_h = float(env.t2g[fstart]) if env.t2g is not None and math.isfinite(env.t2g[fstart]) else None
        info: dict = {}
        fixed = repair(graph, vehicle, options, int(start), int(goal), actions, fastest_h=fast_h, info=info)
        if fixed is not None and (not arrived or fixed[1] / 60.0 < policy_h - 1e-9):
            trip = build_trip(graph, name, vehicle, options, int(start), int(goal), fixed[0],
                              extra_options={**extra, "stops_from": "schedule", "corridor": info["corridor"]})
            if not trip.feasible:
                trip = None
    if trip is None:
        # the shared simulator re-simulates SoC and time from the actions on the real graph (legs included) and
        # downgrades a plan that runs below the reserve or arrives below the arrival minimum
        trip = build_trip(graph, name, vehicle, options, int(start), int(goal), actions, feasible=bool(arrived),
                          reason="" if arrived else reason, extra_options=extra)
    trip.planning_s = time.perf_counter() - t0
    return trip


def folded_view(graph, vehicle, options: PlanOptions) -> FoldedStations:
    """The policy's folded view of ``graph`` (:func:`vega_core.rl.stations_view.fold_stations`), cached on the
    graph per site-power setting (it decides which site serves an attach point shared by several)."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    table = charging_table(graph, vehicle, options)
    key = ("folded", bool(options.site_power), vehicle.battery_kwh, vehicle.dc_max_kw)
    if key not in c:
        for k in [k for k in c if isinstance(k, tuple) and k[0] == "folded"][:-3]:
            c.pop(k)
        c[key] = fold_stations(graph, table.cap_kw[table.curve_of])
    return c[key]


#: the guards ``vega``, ``vega-norepair`` and ``vega-noexit`` share (the first two add the session-length guard)
_VEGA_GUARDS = {"loop_guard": LOOP_GUARD, "feasibility_mask": True, "topup_guard_pct": TOPUP_GUARD_PCT,
                "macro_guard": MACRO_GUARD, "topup_need": TOPUP_NEED, "strand_guard": STRAND_GUARD}


@register_planner("vega", "VEGA policy, greedy roll-out with deployment guards (feasibility mask, no top-ups >= 25 % "
                          "unless needed, macro forward only while the SoC covers the next leg, leave a charger once "
                          "the next leg + 10 % is covered, charge first when the next charger is out of reach), then "
                          "the fastest stops on its road path and on the fastest roads between them")
def plan_vega(graph, start, goal, vehicle, options):
    return rollout(graph, start, goal, vehicle, options, **_VEGA_GUARDS, charge_exit_margin_pct=CHARGE_EXIT_MARGIN_PCT,
                   charge_schedule=CHARGE_SCHEDULE, name="vega")


@register_planner("vega-norepair", "VEGA policy with the deployment guards of 'vega', its own stops kept (no "
                                   "stop schedule)")
def plan_vega_norepair(graph, start, goal, vehicle, options):
    return rollout(graph, start, goal, vehicle, options, **_VEGA_GUARDS, charge_exit_margin_pct=CHARGE_EXIT_MARGIN_PCT,
                   name="vega-norepair")


@register_planner("vega-noexit", "VEGA policy, guards of 'vega' without the session-length guard (policy ends sessions)")
def plan_vega_noexit(graph, start, goal, vehicle, options):
    return rollout(graph, start, goal, vehicle, options, **_VEGA_GUARDS, name="vega-noexit")


@register_planner("vega-noprogress", "VEGA policy, guards of 'vega' before issue 6 (no macro / need-aware top-up / "
                                      "session-length guard)")
def plan_vega_noprogress(graph, start, goal, vehicle, options):
    return rollout(graph, start, goal, vehicle, options, loop_guard="none", feasibility_mask=True,
                   topup_guard_pct=TOPUP_GUARD_PCT, macro_guard="none", name="vega-noprogress")


@register_planner("vega-raw", "VEGA policy, greedy roll-out without deployment guards")
def plan_vega_raw(graph, start, goal, vehicle, options):
    return rollout(graph, start, goal, vehicle, options, loop_guard="none", feasibility_mask=False,
                   topup_guard_pct=None, name="vega-raw")


def _paper_policy() -> Path:
    pol = Path(os.environ.get("VEGA_PAPER_POLICY") or PAPER_POLICY)
    if not pol.is_file():
        raise FileNotFoundError(f"no paper-action-set policy at {pol}: train one with "
                                f"'vega train --action-set paper --out {pol}'")
    return pol


@register_planner("vega-paper", "VEGA, paper-faithful action set (haversine top-8, charge at chargers), no guards")
def plan_vega_paper(graph, start, goal, vehicle, options):
    pol = _paper_policy()
    return rollout(graph, start, goal, vehicle, options, loop_guard="none", feasibility_mask=False,
                   topup_guard_pct=None, policy=pol, action_set="paper", name="vega-paper")


@register_planner("vega-paper-guarded", "VEGA, paper action set with deployment guards (loop guard + feasibility)")
def plan_vega_paper_guarded(graph, start, goal, vehicle, options):
    pol = _paper_policy()
    return rollout(graph, start, goal, vehicle, options, loop_guard="visited", feasibility_mask=True,
                   topup_guard_pct=None, policy=pol, action_set="paper", name="vega-paper-guarded")
