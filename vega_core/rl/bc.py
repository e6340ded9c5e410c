"""Phase A: teacher trajectories and behaviour cloning, ``L_BC = -sum log pi(a_teacher | s)`` (paper eq. bc_loss).

The teacher is the energy-aware A* planner (``"astar"``, in its binned setting with the policy's 5 % charge
actions: :data:`~vega_core.planners.astar.BINNED_ASTAR_CONFIG`) when it is available,
otherwise :func:`fastest_path_teacher` (time-shortest path + charge-when-needed). Each teacher trip is
replayed in :class:`~vega_core.rl.env.EVRoutingEnv`; a move maps to the slot of the teacher's next node among
the 8 ranked candidates. When that node is not among them (a node with more than 8 out-neighbours) the
trajectory is cut there and counted against *coverage*.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from vega_core.energy.physics import DEFAULT_CHARGING_CURVE
from vega_core.planners.trip import PlanOptions
from vega_core.rl.features import CHARGE_ACTION, N_ACTIONS, normalise
from vega_core.rl.policy import MaskedPolicy

TeacherSteps = list[tuple[str, int]]  # [("move"|"charge", node after the step), ...]


@dataclass
class TeacherData:
    """Behaviour-cloning data set.

    Attributes
    ----------
    obs : (n, D) float64      raw observations (D = 26, or 32 for the 'vehicle' observation)
    masks : (n, 9) bool       action masks
    actions : (n,) int64      teacher actions in the 9-action space
    stats : dict              trips, moves, covered moves, coverage, charge actions, failures
    """

    obs: np.ndarray
    masks: np.ndarray
    actions: np.ndarray
    stats: dict = field(default_factory=dict)


def fastest_path_teacher(graph, tables, start: int, goal: int, options: PlanOptions,
                         margin_pct: float = 10.0) -> TeacherSteps | None:
    """Time-shortest path (Dijkstra on edge time) with charging to the cap wherever the next charger on the
    path (or the goal) would otherwise be reached below ``reserve + margin_pct``. ``None`` when unreachable or
    infeasible with this rule."""
    from scipy.sparse.csgraph import dijkstra

    d0 = float(tables.dist_km(start, goal))
    limit = 3.0 * d0 / 40.0 + 1.0  # hours: generous bound keeps the search local on big graphs
    dist, pred = dijkstra(tables.time_csr(), indices=start, return_predecessors=True, limit=limit)
    if not np.isfinite(dist[goal]):
        return None
    path = [goal]
    while path[-1] != start:
        path.append(int(pred[path[-1]]))
    path.reverse()
    # edge ids along the path
    edges = []
    for u, v in zip(path[:-1], path[1:], strict=True):
        row = tables.nbr[u, : tables.degree[u]]
        j = np.flatnonzero(row == v)
        cand = tables.nbr_edge[u, j]
        edges.append(int(cand[np.argmin(tables.edge_time_h[cand])]))
    soc_cost = 100.0 * tables.edge_energy_kwh[np.asarray(edges, dtype=np.int64)] / tables.battery_kwh
    cum = np.concatenate([[0.0], np.cumsum(soc_cost)])  # SoC used from start to path[i]
    stops = [i for i, v in enumerate(path) if tables.is_charger[v]] + [len(path) - 1]
    cap, floor = options.charge_cap_pct, options.reserve_pct + margin_pct
    soc = options.initial_soc_pct
    steps: TeacherSteps = []
    for i, v in enumerate(path):
        if i > 0:
            soc -= soc_cost[i - 1]
            if soc <= options.reserve_pct:
                return None
            steps.append(("move", v))
        if tables.is_charger[v] and i < len(path) - 1:
            nxt = next(j for j in stops if j > i)
            if soc - (cum[nxt] - cum[i]) < floor:
                while soc < cap:
                    soc = min(cap, soc + 5.0)
                    steps.append(("charge", v))
    return steps


def trip_to_steps(trip) -> TeacherSteps:
    """Teacher steps from a planner :class:`~vega_core.planners.trip.Trip`."""
    return [(s.action, int(s.node)) for s in trip.steps]


def collect_teacher_data(graph, tables, pairs: list[tuple[int, int]], options: PlanOptions, vehicle,
                         teacher: str = "auto", reward=None, nmax_factor: float = 3.0,
                         progress: bool = True, env_kwargs: dict | None = None,
                         socs: np.ndarray | None = None) -> TeacherData:
    """Run the teacher on ``pairs`` and replay its trips in the environment.

    Parameters
    ----------
    teacher : str  ``"astar"`` (registry), ``"path"`` (:func:`fastest_path_teacher`) or ``"auto"``
    socs : (len(pairs),) float, optional  initial SoC per pair, % (default ``options.initial_soc_pct``)
    """
    from dataclasses import replace

    from vega_core.rl.env import EVRoutingEnv

    plan = None
    if teacher in ("auto", "astar"):
        from vega_core.planners.registry import available_planners

        info = available_planners().get("astar")
        if info is None and teacher == "astar":
            raise ValueError("teacher 'astar' is not registered (vega_core.planners.astar missing); use 'path'")
        if info is not None:  # the paper's binned A*: 5 % charge actions, the policy's own action space
            from functools import partial

            from vega_core.planners.astar import BINNED_ASTAR_CONFIG, plan_search

            plan = partial(plan_search, cfg=BINNED_ASTAR_CONFIG, planner="astar")
    elif teacher != "path":
        raise ValueError(f"unknown teacher {teacher!r}: use 'auto', 'astar' or 'path'")
    used = "astar" if plan is not None else "path"
    from vega_core.planners.simulate import charging_table

    env = EVRoutingEnv(tables, reward=reward, options=options, nmax_factor=nmax_factor,
                       charging_curve=DEFAULT_CHARGING_CURVE, site_charging=charging_table(graph, vehicle, options),
                       **(env_kwargs or {}))
    obs, masks, acts = [], [], []
    st = {"teacher": used, "trips": 0, "failed": 0, "moves": 0, "covered_moves": 0, "charges": 0, "cut": 0, "top1": 0}
    it = pairs
    if progress:
        from rich.progress import track

        it = track(pairs, description=f"teacher ({used})")
    for k, (start, goal) in enumerate(it):
        steps = None
        opt_k = options if socs is None else replace(options, initial_soc_pct=float(socs[k]))
        try:
            if plan is not None:
                trip = plan(graph, int(start), int(goal), vehicle, opt_k)
                steps = trip_to_steps(trip) if trip.feasible else None
            else:
                steps = fastest_path_teacher(graph, tables, int(start), int(goal), opt_k)
        except (ValueError, RuntimeError):
            steps = None
        if not steps:
            st["failed"] += 1
            continue
        st["trips"] += 1
        env.reset(options={"start": int(start), "goal": int(goal), "soc": opt_k.initial_soc_pct})
        for kind, node in steps:
            m = env.action_masks()
            if kind == "charge":
                if not m[CHARGE_ACTION]:
                    break
                a = CHARGE_ACTION
                st["charges"] += 1
            else:
                st["moves"] += 1
                slots = np.flatnonzero(env.cand_nodes == node)
                if slots.size == 0:
                    st["cut"] += 1
                    break
                st["covered_moves"] += 1
                a = int(slots[0])
                st["top1"] += int(a == 0)
            obs.append(env._obs())
            masks.append(m)
            acts.append(a)
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
    st["coverage"] = st["covered_moves"] / st["moves"] if st["moves"] else float("nan")
    st["samples"] = len(acts)
    st["top1_rate"] = st["top1"] / st["covered_moves"] if st["covered_moves"] else float("nan")
    if not acts:
        return TeacherData(np.zeros((0, env.obs_dim)), np.zeros((0, N_ACTIONS), bool), np.zeros(0, np.int64), st)
    return TeacherData(np.asarray(obs), np.asarray(masks), np.asarray(acts, dtype=np.int64), st)


def train_bc(policy: MaskedPolicy, data: TeacherData, epochs: int = 10, lr: float = 1e-3, batch_size: int = 512,
             seed: int = 0) -> dict:
    """Minimise ``-mean log pi(a_teacher | s)`` over ``data``; returns final loss and accuracy."""
    if data.actions.size == 0:
        raise ValueError("behaviour cloning needs at least one teacher sample (all teacher trips failed?)")
    g = torch.Generator().manual_seed(seed)
    x = torch.from_numpy(normalise(data.obs))
    m = torch.from_numpy(data.masks)
    a = torch.from_numpy(data.actions)
    opt = torch.optim.Adam(policy.actor.parameters(), lr=lr)
    ce = nn.CrossEntropyLoss()
    n = a.shape[0]
    loss_v = float("nan")
    for _ in range(epochs):
        perm = torch.randperm(n, generator=g)
        for i in range(0, n, batch_size):
            idx = perm[i:i + batch_size]
            loss = ce(policy.masked_logits(x[idx], m[idx]), a[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            loss_v = float(loss.detach())
    with torch.no_grad():
        lg = policy.masked_logits(x, m)
        acc = float((lg.argmax(-1) == a).float().mean())
        nll = float(ce(lg, a))
    return {"bc_loss": nll, "bc_accuracy": acc, "bc_samples": int(n), "bc_last_batch_loss": loss_v}
