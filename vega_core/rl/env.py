"""The charge-aware routing MDP (paper Sec. IV-C) as a gymnasium environment over a real road graph.

- Observation: the 26 values of Table II with their definitions (:func:`vega_core.rl.features.raw_observation`);
  the policy normalises them (:func:`vega_core.rl.features.normalise`).
- Actions: ``0..7`` = the 8 out-neighbours ranked by haversine distance to the goal, ``8`` = charge 5 %.
  :meth:`EVRoutingEnv.action_masks` masks padded slots, and charge when not at a charger or ``b >= b_max``.
  Optional deployment masks (off by default, the paper-faithful setting): ``feasibility_mask`` drops moves
  that would end at or below the reserve, ``loop_guard="visited"`` keeps only the least-visited candidates.
  ``macro_guard`` / ``topup_need`` (issue 6) keep the charger macro from hopping backwards while the SoC
  covers the next leg, and let a needed stop start above the top-up threshold.
- Dynamics: one step per edge (energy and time from :mod:`vega_core.energy.physics`) or per 5 % charge action
  (:func:`~vega_core.energy.physics.charge_step`, time from the charging curve).
- Termination: ``D_t < 5 km`` (success), ``b_t <= reserve`` (depletion, reserve 0 in the paper),
  truncation at ``t >= N_max``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np

from vega_core.energy.physics import DEFAULT_CHARGING_CURVE, charge_step, soc_after_move_pct
from vega_core.planners.kernels import dijkstra_kernel
from vega_core.planners.trip import PlanOptions
from vega_core.rl.features import (
    CHARGE_ACTION,
    K_NEIGHBOURS,
    N_ACTIONS,
    NEAR_GOAL_KM,
    GraphTables,
    curriculum_stage_for,
    first_target_kwh,
    need_ahead_pct,
    obs_dim,
    rank_neighbours,
    raw_observation,
    reduced_times,
)
from vega_core.rl.reward import RewardConfig, step_reward

LOOP_GUARDS = ("none", "visited", "repeat")
LOOP_REPEAT_VISITS = 3  #: ``loop_guard="repeat"``: the least-visited rule acts at a node reached this many times
MACRO_GUARDS = ("none", "progress", "need-progress")
RANKINGS = ("haversine", "network")
NEED_DETOUR_H = 0.05  #: "extended-need": chargers within 3 min of detour count as "ahead"
V_REF_KMH = 100.0  #: converts time-to-goal differences to km in the "network" ranking


def env_kwargs(action_set: str) -> dict:
    """Environment options of an action set: ``"paper"``, ``"extended"`` (network ranking + charger macro) or
    ``"extended-need"`` (extended + the charge-stop observation features, see ``need_features``)."""
    if action_set == "paper":
        return {"ranking": "haversine", "charge_macro": False}
    if action_set == "extended":
        return {"ranking": "network", "charge_macro": True}
    if action_set == "extended-need":
        return {"ranking": "network", "charge_macro": True, "need_features": True}
    raise ValueError(f"unknown action set {action_set!r}: use 'paper', 'extended' or 'extended-need'")


@dataclass
class StepRecord:
    """One applied transition (for building a :class:`~vega_core.planners.trip.Trip`)."""

    action: str  # "move" | "charge"
    node: int  # node after the step
    edge: int  # edge id (-1 for charge)
    energy_kwh: float
    dt_h: float
    soc_pct: float


class EVRoutingEnv(gym.Env):
    """Charge-aware EV routing on a :class:`~vega_core.graph.road_graph.RoadGraph`.

    Parameters
    ----------
    tables : GraphTables
        Precomputed per-graph tables (:meth:`GraphTables.build`).
    reward : RewardConfig
        Reward coefficients.
    options : PlanOptions
        Initial SoC (default for resets), reserve (depletion threshold), charge cap, stop overhead.
    sampler : callable, optional
        ``sampler(rng) -> (start, goal, stage)`` used by :meth:`reset` when no start/goal is given.
    nmax_factor : float
        N_max = ``nmax_factor * D_0 / median edge length`` plus charging room (see :meth:`GraphTables.n_max`).
    charging_curve : object
        Charging curve with ``charge_time_min(b1, b2)``.
    feasibility_mask : bool
        Deployment-time mask of moves whose SoC after the edge is at or below the reserve.
    loop_guard : str
        ``"none"`` (paper), ``"visited"``: only the least-visited candidate moves stay unmasked, or ``"repeat"``
        (issue 15): the same, only at a node the episode has reached :data:`LOOP_REPEAT_VISITS` times (a greedy
        roll-out caught in a cycle, e.g. two nodes swapped back and forth until ``N_max``).
    record : bool
        Keep :class:`StepRecord` history (``self.history``) for trip building.
    charge_macro : bool
        Extended action set (off = the paper's): away from a charger, action 8 means "drive to the best
        reachable charger ahead" (time-shortest path, least ``time to charger + time from it to
        goal``, chargers not visited yet, see :meth:`_drive_to_charger`), executed edge by edge with the same
        physics as one decision step. The paper's observation has no direction to chargers, so without it a
        policy can only charge where it happens to pass one.
    ranking : str
        ``"haversine"`` (paper): candidates ranked by the neighbour's haversine distance to the goal.
        ``"network"`` (extended): ranked by road-network time to the goal through the neighbour (one bounded
        backward Dijkstra on edge time per episode, up to 3x the start's time); the neighbour features are then ``D_t + v_ref (T_k - T_t)`` km,
        the haversine distance adjusted by the time the move loses against the best one (``v_ref`` 100 km/h),
        so they keep their meaning of "distance to goal after the move" and padded slots stay ``D_t``.
    start_soc_range : (float, float), optional
        For sampled episodes, draw the initial SoC uniformly from this range (%) instead of
        ``options.initial_soc_pct`` (training: exposes charging decisions on short routes).
    topup_guard_pct : float, optional
        Deployment guard: at a charger, starting a new charge session is masked while ``b_t`` is at or above
        this SoC (no top-ups on the expensive part of the charging curve). None (default): off.
    need_features : bool
        Needs ``ranking="network"``. Observation slots 12 and 25 (redundant with ``b_t`` in the paper's table)
        hold the SoC needed to reach the nearest charger ahead (small detour allowed) and the next charger on
        the fastest path, the goal counting as a charger (:meth:`need_ahead`): without them the policy cannot tell when a charge
        session has enough energy for the next leg, and the A* teacher's stop lengths are not learnable.
    macro_guard : str
        Deployment guard on the charger macro (needs ``ranking="network"`` to act; issue 6). ``"none"``
        (default, as trained): the smallest-detour unvisited charger in range, even one behind the vehicle.
        ``"progress"``: only chargers strictly closer to the goal in network time (``T(c) < T(node)``); with
        none in range the macro is a masked no-op. ``"need-progress"``: ``"progress"`` while the SoC above
        the reserve already reaches the nearest charger ahead or the goal (``need_ahead()[0]``), ``"none"``
        otherwise (a low battery may still go back to a charger). Without a guard, in front of a wide charger
        gap the policy calls the macro with enough charge for the next leg, the macro drives backwards to a
        charger not visited yet, and the vehicle hops from charger to charger until N_max or depletion.
    topup_need : bool
        With ``topup_guard_pct``: a new stop above the threshold is still allowed when the SoC above the
        reserve does not reach the nearest charger ahead (``need_ahead()[0]``). Default off (as before).
    charge_exit_margin_pct : float, optional
        Deployment guard on session length (needs ``ranking="network"``): the policy still decides where to
        stop, a session then lasts until the SoC reaches :meth:`charge_exit_level_pct` (reserve + this margin
        (%) + the SoC needed for the goal when that fits under the cap, i.e. the last stop, else for the nearest
        charger ahead, ``need_ahead()[0]``): moves are masked below that level, charging above it. None
        (default, as trained): the policy decides when to leave.
    observation : str
        ``"table2"`` (default: the paper's 26 values) or ``"vehicle"`` (26 + the six named slots of
        :data:`vega_core.rl.features.VEHICLE_OBS_NAMES`: the car, the next charge step's minutes here, the
        reserve; issue 15). Needs ``vehicle_obs`` or ``conditions``.
    vehicle_obs : (4,) array, optional
        :func:`vega_core.rl.features.vehicle_features` of the car ``tables`` was built for.
    conditions : Conditions, optional
        Randomised training conditions (:class:`vega_core.rl.conditions.Conditions`): each sampled episode
        draws a car (its tables, site charging and features replace the environment's) and a reserve (also the
        arrival minimum), then the initial SoC from ``start_soc_range`` above that reserve.
    strand_guard : bool
        Deployment guard (needs the network ranking and the charger macro): away from a charger, while the SoC
        above the reserve does not reach the nearest charger ahead or the goal (``need_ahead()[0]``), only the
        drive-to-charger macro stays unmasked (once it finds no charger in range it is masked at that node and
        the moves come back). Without it a policy could leave a charger at the cap in front of a gap wider than
        one charge and run flat on the fastest route instead of detouring to another charger. Default off.
    """

    metadata = {"render_modes": []}

    def __init__(self, tables: GraphTables, reward: RewardConfig | None = None,
                 options: PlanOptions | None = None, sampler: Callable | None = None,
                 nmax_factor: float = 3.0, charging_curve=DEFAULT_CHARGING_CURVE,
                 feasibility_mask: bool = False, loop_guard: str = "none", record: bool = False,
                 charge_macro: bool = False, ranking: str = "haversine",
                 start_soc_range: tuple[float, float] | None = None,
                 topup_guard_pct: float | None = None, need_features: bool = False,
                 macro_guard: str = "none", topup_need: bool = False,
                 charge_exit_margin_pct: float | None = None, strand_guard: bool = False,
                 site_charging=None, site_legs=None, observation: str = "table2",
                 vehicle_obs: np.ndarray | None = None, conditions=None) -> None:
        if ranking not in RANKINGS:
            raise ValueError(f"unknown candidate ranking {ranking!r}: use one of {RANKINGS}")
        if need_features and ranking != "network":
            raise ValueError("need_features needs ranking='network'")
        if macro_guard not in MACRO_GUARDS:
            raise ValueError(f"unknown macro guard {macro_guard!r}: use one of {MACRO_GUARDS}")
        if topup_need and ranking != "network":
            raise ValueError("topup_need needs ranking='network'")
        if charge_exit_margin_pct is not None and (ranking != "network" or not charge_exit_margin_pct >= 0):
            raise ValueError("charge_exit_margin_pct needs ranking='network' and a margin >= 0 %")
        if loop_guard not in LOOP_GUARDS:
            raise ValueError(f"unknown loop guard {loop_guard!r}: use one of {LOOP_GUARDS}")
        if nmax_factor <= 0:
            raise ValueError("nmax_factor must be > 0")
        self.observation = observation
        self.obs_dim = obs_dim(observation)
        if observation == "vehicle" and vehicle_obs is None and conditions is None:
            raise ValueError("the 'vehicle' observation needs vehicle_obs (vehicle_features of the car) or conditions")
        self.vehicle_obs = None if vehicle_obs is None else np.asarray(vehicle_obs, dtype=np.float64)
        self.conditions = conditions
        self.vehicle_name = ""  #: the drawn car's name under ``conditions``
        self.tables = tables
        self.reward_cfg = reward or RewardConfig()
        self.plan_options = options or PlanOptions()
        self.sampler = sampler
        self.nmax_factor = float(nmax_factor)
        self.curve = charging_curve
        self.site_charging = site_charging  # per-node SiteCharging (site power); None: ``charging_curve`` everywhere
        # (out_kwh, out_h, in_kwh, in_h) per node: the access legs of a station folded onto its attach point
        # (vega_core.rl.stations_view); a stop drives the leg out first, the next move drives it back
        self.site_legs = site_legs
        self._leg_back = False
        self._level_cache: dict[int, float] = {}
        #: the floor the environment keeps (%): the trip's reserve, plus the longest folded access leg so that a
        #: stop reached at this floor still reaches its station above the reserve
        self.reserve_pct = float(self.plan_options.reserve_pct)
        if site_legs is not None and np.size(site_legs[0]):
            self.reserve_pct += 100.0 * float(np.max(site_legs[0])) / float(tables.battery_kwh)
        self.feasibility_mask = bool(feasibility_mask)
        self.loop_guard = loop_guard
        self.record = bool(record)
        self.charge_macro = bool(charge_macro)
        self.ranking = ranking
        self.t2g: np.ndarray | None = None
        self._reduced_w: np.ndarray | None = None
        self.start_soc_range = start_soc_range
        self.topup_guard_pct = topup_guard_pct
        self.need_features = bool(need_features)
        self.macro_guard = macro_guard
        self.topup_need = bool(topup_need)
        self.charge_exit_margin_pct = charge_exit_margin_pct
        if strand_guard and (ranking != "network" or not charge_macro):
            raise ValueError("strand_guard needs ranking='network' and the charger macro")
        self.strand_guard = bool(strand_guard)
        self._ws = None
        self._chg_target = None
        self._need_cache: dict[int, tuple[float, float, float]] = {}
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float64)
        self._base_options = self.plan_options
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        self.node = self.goal = -1
        self._macro_failed_at = -1
        self.history: list[StepRecord] = []

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        ``options`` may hold ``start``, ``goal`` (nodes), ``soc`` (%, default ``PlanOptions.initial_soc_pct``)
        and ``stage`` (curriculum stage; default from D_0). Without start/goal the ``sampler`` is used.
        """
        super().reset(seed=seed)
        options = options or {}
        if "start" in options and "goal" in options:
            start, goal = int(options["start"]), int(options["goal"])
            stage = options.get("stage")
        elif self.sampler is not None:
            start, goal, stage = self.sampler(self.np_random)
        else:
            raise ValueError("reset() needs options={'start': node, 'goal': node} or an environment sampler")
        n = self.tables.n_nodes
        if not (0 <= start < n and 0 <= goal < n):
            raise ValueError(f"start {start} / goal {goal} outside the graph's 0..{n - 1} nodes")
        sampled = "soc" not in options and "start" not in options
        if sampled and self.conditions is not None:
            self._use_conditions(*self.conditions.draw(self.np_random))
        elif self.observation == "vehicle" and self.vehicle_obs is None:
            raise ValueError("an explicit start/goal keeps the environment's own car: give vehicle_obs "
                             "(vehicle_features of the car the tables were built for)")
        soc = float(options.get("soc", self.plan_options.initial_soc_pct))
        if sampled and self.start_soc_range is not None:
            lo, hi = self.start_soc_range
            if self.conditions is not None:  # start at least 10 points above the drawn reserve
                lo = min(max(lo, self.plan_options.reserve_pct + 10.0), hi)
            soc = float(self.np_random.uniform(lo, hi))
        if not 0.0 < soc <= 100.0:
            raise ValueError(f"initial SoC {soc}% outside (0, 100]")
        self.node, self.goal = start, goal
        self.soc = soc
        self.t = 0
        self.d0 = float(self.tables.dist_km(start, goal))
        self.d_t = self.d0
        self.stage = int(stage) if stage is not None else curriculum_stage_for(self.d0)
        self.n_max = self.tables.n_max(self.d0, self.nmax_factor)
        self.energy_kwh = 0.0
        self.dist_km = 0.0
        self.time_h = 0.0
        self.session_start_soc = soc
        self.in_session = False
        self.visits: dict[int, int] = {start: 1}
        self._macro_failed_at = -1
        self._leg_back = False
        self.history = []
        if self.ranking == "network":
            # backward fastest-time search from the goal, bounded at 3x the start's time to the goal
            self.t2g = self.tables.time_to_goal(goal, stop_node=start, stop_factor=3.0)
        self._reduced_w = None
        self._chg_target = None
        self._need_cache: dict[int, tuple[float, float, float]] = {}
        self._refresh()
        return self._obs(), self._info()

    def step(self, action: int):
        a = int(action)
        if not 0 <= a < N_ACTIONS:
            raise ValueError(f"action {action} outside 0..{N_ACTIONS - 1}")
        cap = self.plan_options.charge_cap_pct
        d_prev = self.d_t
        invalid = charged = started = completed = False
        dt_h = 0.0
        if a == CHARGE_ACTION:
            if self.tables.is_charger[self.node] and self.soc < cap:
                started = not self.in_session
                leg_h = 0.0
                if started and self.site_legs is not None and not self._leg_back:
                    leg_h = self._drive_leg(0)
                    self._leg_back = True
                if started:
                    self.session_start_soc = self.soc
                b1 = charge_step(self.soc, cap)
                dt_h = self._charge_min(b1) / 60.0
                if started:
                    dt_h += self.plan_options.stop_overhead_min / 60.0
                dt_h += leg_h
                self.soc = b1
                charged = True
                completed = b1 >= cap
                self.in_session = True
                self._log("charge", self.node, -1, 0.0, dt_h)
            elif self.charge_macro and not self.tables.is_charger[self.node]:
                dt_h = self._drive_to_charger()  # (never at a charger, so never on a folded leg)
                invalid = dt_h is None
                if invalid:
                    self._macro_failed_at = self.node  # masked until the vehicle moves
                dt_h = dt_h or 0.0
            else:
                invalid = True
        else:
            e = int(self.cand_edges[a])
            if e < 0:
                invalid = True  # padded slot: null action, stays at the node
            else:
                tb = self.tables
                dt_h = self._drive_leg(2) if self._leg_back else 0.0
                self._leg_back = False
                energy = float(tb.edge_energy_kwh[e])
                dt_h += float(tb.edge_time_h[e])
                self.soc = float(soc_after_move_pct(self.soc, energy, tb.battery_kwh))
                self.energy_kwh += energy
                self.dist_km += float(tb.edge_length_km[e])
                self.node = int(self.cand_nodes[a])
                self._visit(self.node)
                self.in_session = False
                self._log("move", self.node, e, energy, dt_h)
        self.time_h += dt_h
        self.t += 1
        self._refresh()
        arrived = self.d_t < NEAR_GOAL_KM and self.arrival_ok()
        depleted = self.soc <= self.reserve_pct
        terminated = arrived or depleted
        truncated = (not terminated) and self.t >= self.n_max
        r, parts = step_reward(
            self.reward_cfg, d_prev_km=d_prev, d_now_km=self.d_t, soc_pct=self.soc, dt_h=dt_h, charged=charged,
            session_started=started, session_completed=completed, session_start_soc_pct=self.session_start_soc,
            cap_pct=cap, dist_charger_km=float(self.tables.dist_charger_km[self.node]), invalid=invalid,
            arrived=arrived, depleted=depleted, timed_out=truncated)
        info = self._info()
        info.update(reward_parts=parts, arrived=arrived, depleted=depleted, invalid=invalid)
        return self._obs(), float(r), bool(terminated), bool(truncated), info

    def action_masks(self) -> np.ndarray:
        """(9,) bool: valid actions (padded slots and disallowed charge masked; optional deployment masks)."""
        m = np.zeros(N_ACTIONS, dtype=bool)
        m[:K_NEIGHBOURS] = self.cand_edges >= 0
        at_chg = bool(self.tables.is_charger[self.node])
        m[CHARGE_ACTION] = (at_chg and self.soc < self.plan_options.charge_cap_pct) or \
            (self.charge_macro and not at_chg and self._macro_failed_at != self.node)
        if self.topup_guard_pct is not None and at_chg and not self.in_session \
                and self.soc >= self.topup_guard_pct and m[:K_NEIGHBOURS].any() \
                and not (self.topup_need and self.need_ahead()[0] >= self.soc - self.reserve_pct):
            m[CHARGE_ACTION] = False  # deployment guard: no new stop while the SoC is still high
        if self.charge_exit_margin_pct is not None and at_chg and self.in_session and m[:K_NEIGHBOURS].any():
            # deployment guard on the session length: it ends at the exit level (the next leg plus the margin)
            level = self.charge_exit_level_pct()
            if self.soc >= level:
                m[CHARGE_ACTION] = False
            elif m[CHARGE_ACTION]:
                m[:K_NEIGHBOURS] = False  # no early exit either: leaving below the level depleted on a tail
        if self.strand_guard and not at_chg and m[CHARGE_ACTION] \
                and self.soc - self.reserve_pct < self.need_ahead()[0]:
            m[:K_NEIGHBOURS] = False  # deployment guard: the next charger ahead is out of reach, charge first
        moves = m[:K_NEIGHBOURS].copy()
        if self.feasibility_mask and moves.any():
            e = self.cand_edges[moves]
            back = float(self.site_legs[2][self.node]) if self._leg_back else 0.0  # the leg back first
            tb = self.tables
            draw = tb.edge_energy_kwh[e] if tb.edge_peak_kwh is None else tb.edge_peak_kwh[e]
            after = self.soc - 100.0 * (draw + back) / tb.battery_kwh
            ok = after > self.reserve_pct
            if ok.any() or m[CHARGE_ACTION]:
                moves[np.flatnonzero(moves)] = ok
        if moves.any() and (self.loop_guard == "visited" or (
                self.loop_guard == "repeat" and self.visits.get(self.node, 0) >= LOOP_REPEAT_VISITS)):
            idx = np.flatnonzero(moves)
            counts = np.array([self.visits.get(int(v), 0) for v in self.cand_nodes[idx]])
            moves[idx] = counts == counts.min()
        m[:K_NEIGHBOURS] = moves
        if not m.any():
            m[0] = True  # dead end without charger: the null action keeps the episode well-defined
        return m

    def arrival_ok(self) -> bool:
        """Near the goal (``D_t < 5 km``), whether the rest of the way keeps the trip's floors: the SoC minus the
        most the fastest path to the goal draws (:meth:`need_goal`) stays at or above the arrival minimum and
        above the reserve. Without the network ranking (the paper's action set) it is always True, as in the
        paper. Without this check an episode could end 5 km out with the charge the last few km need missing
        (the deployed roll-out then arrived below the arrival minimum)."""
        if self.t2g is None:
            return True
        o = self.plan_options
        left = self.soc - self.need_goal()
        return left >= o.arrive_floor_pct and left > o.reserve_pct

    def charge_exit_level_pct(self) -> float:
        """SoC (%) at which ``charge_exit_margin_pct`` ends a session here: reserve + margin + the need to reach
        the goal when that fits under the charge cap (the last stop), else the need to reach the nearest charger
        ahead (:meth:`need_ahead`). ``inf`` when the guard is off."""
        if self.charge_exit_margin_pct is None:
            return np.inf
        base = self.reserve_pct + self.charge_exit_margin_pct
        goal_level = base + self.need_goal() + (self.plan_options.arrive_floor_pct - self.plan_options.reserve_pct)
        if goal_level <= self.plan_options.charge_cap_pct:
            return goal_level
        return max(base + self.need_ahead()[0], self.efficient_level_pct())

    def efficient_level_pct(self) -> float:
        """SoC (%) of the least time per % for a stop here from the reserve, the per-stop overhead included
        (:func:`vega_core.energy.charging.efficient_stop_soc`; 0 without a site-charging table): with a 5 min
        overhead and the Model 3 curve about 45 % at a fast site, 65 % at a 72 kW one; about 24 % with none."""
        if self.site_charging is None:
            return 0.0
        from vega_core.energy.charging import efficient_stop_soc

        o = self.plan_options
        k = int(self.site_charging.curve_of[self.node])
        hit = self._level_cache.get(k)
        if hit is None:
            hit = efficient_stop_soc(self.site_charging, self.node, o.reserve_pct, o.stop_overhead_min,
                                     o.charge_cap_pct)
            self._level_cache[k] = hit
        return hit

    # ------------------------------------------------------------------ internals
    def _use_conditions(self, ctx, reserve_pct: float) -> None:
        """Drive ``ctx`` (:class:`vega_core.rl.conditions.VehicleContext`) with ``reserve_pct`` as the reserve
        and the arrival minimum from this episode on."""
        self.tables = ctx.tables
        self.site_charging = ctx.site_charging
        self.vehicle_obs = ctx.features
        self.vehicle_name = ctx.name
        self.plan_options = replace(self._base_options, reserve_pct=float(reserve_pct), arrive_pct=float(reserve_pct))
        self.reserve_pct = float(reserve_pct)
        self._level_cache.clear()

    def _extension(self) -> np.ndarray:
        """(6,) the ``"vehicle"`` slots 26-31 (:data:`vega_core.rl.features.VEHICLE_OBS_NAMES`)."""
        step_min = 0.0
        cap = self.plan_options.charge_cap_pct
        if self.tables.is_charger[self.node] and self.soc < cap:
            step_min = self._charge_min(charge_step(self.soc, cap))
        # the floor the episode keeps: the reserve, plus the longest folded access leg in deployment (see __init__)
        return np.concatenate([self.vehicle_obs, [step_min, self.reserve_pct]])

    def _charge_min(self, to_pct: float) -> float:
        """Minutes to charge from the current SoC to ``to_pct`` here: the site's table when there is one, else the
        environment's one charging curve."""
        if self.site_charging is not None:
            return self.site_charging.charge_time_min(self.node, self.soc, to_pct)
        return float(self.curve.charge_time_min(self.soc, to_pct))

    def _drive_leg(self, k: int) -> float:
        """Drive the folded station's leg at this node (``k`` 0: out to the site, 2: back): SoC and energy
        bookkeeping; returns its hours."""
        kwh = float(self.site_legs[k][self.node])
        self.soc = float(soc_after_move_pct(self.soc, kwh, self.tables.battery_kwh))
        self.energy_kwh += kwh
        return float(self.site_legs[k + 1][self.node])

    def _drive_to_charger(self) -> float | None:
        """Macro action: drive the fastest path to the best charger reachable on the remaining energy.

        Candidates are the chargers not visited yet whose fastest path keeps the SoC above the reserve
        (Dijkstra on time, pruned by accumulated energy), scored by ``time to the charger + remaining time to
        the goal from it`` (network ranking: exact backward-Dijkstra time; haversine ranking:
        ``d(c, g) / v_ref``). Returns the elapsed hours, or None (no-op) when no charger is reachable.
        """
        tb = self.tables
        avail_kwh = (self.soc - self.reserve_pct) / 100.0 * tb.battery_kwh
        if avail_kwh <= 0:
            return None
        if self.t2g is not None:
            # A*-style: Dijkstra on reduced times w + T(v) - T(u) (T = exact time to goal, so w' >= 0) settles
            # chargers in order of time-to-charger + time-from-charger-to-goal: the first one is the best.
            target = self._unvisited_chargers().copy()  # (it marks the goal too: the macro's goal is a charger)
            target[self.goal] = bool(tb.is_charger[self.goal]) and self.goal not in self.visits
            guard = self.macro_guard
            if guard == "need-progress":
                # the SoC reaches the nearest charger ahead (or the goal): only chargers closer to the goal
                guard = "progress" if self.soc - self.reserve_pct > self.need_ahead()[0] else "none"
            if guard == "progress":
                cn = tb.charger_nodes
                target[cn[self.t2g[cn] >= self.t2g[self.node]]] = False
            _, _, pedge, v = dijkstra_kernel(tb.indptr, tb.indices, self._reduced(), tb.edge_energy_kwh,
                                             int(self.node), float(avail_kwh), target, -1, -1, np.inf)
            if v < 0:
                return None
        else:
            dist, pedge = tb.reachable_tree(self.node, avail_kwh)
            cand = tb.charger_nodes[np.isfinite(dist[tb.charger_nodes])]
            cand = np.array([c for c in cand if c not in self.visits], dtype=np.int64)
            if cand.size == 0:
                return None
            score = dist[cand] + tb.dist_km(cand, self.goal) / V_REF_KMH
            v = int(cand[np.argmin(score)])
        edges = []
        while v != self.node:
            e = int(pedge[v])
            edges.append(e)
            v = int(tb.edge_src[e])
        edges.reverse()
        dt_total = 0.0
        idx = np.asarray(edges, dtype=np.int64)
        for e, energy, km, h, head in zip(edges, tb.edge_energy_kwh[idx].tolist(), tb.edge_length_km[idx].tolist(),
                                          tb.edge_time_h[idx].tolist(), tb.indices[idx].tolist(), strict=True):
            self.soc = float(soc_after_move_pct(self.soc, energy, tb.battery_kwh))
            self.energy_kwh += energy
            self.dist_km += km
            dt_total += h
            self.node = head
            self._visit(head)
            self._log("move", head, e, energy, h)
        self.in_session = False
        return dt_total

    def _refresh(self) -> None:
        self.d_t = float(self.tables.dist_km(self.node, self.goal))
        if self.ranking == "haversine":
            self.cand_nodes, self.cand_edges, self.cand_dists, self.cand_count = \
                self.tables.candidates(self.node, self.goal)
            return
        tb = self.tables
        self.cand_nodes, self.cand_edges, self.cand_dists, self.cand_count = rank_neighbours(
            tb.nbr[self.node], tb.nbr_edge[self.node], int(tb.degree[self.node]), self.t2g, tb.edge_time_h,
            int(self.node), self.d_t, K_NEIGHBOURS, float(V_REF_KMH))

    def need_ahead(self) -> tuple[float, float]:
        """``(need_near_pct, need_path_pct)``: SoC needed to reach the nearest charger ahead (fewest driving
        hours among the chargers not visited yet, not this node, at most ``NEED_DETOUR_H`` of detour over the
        fastest route to the goal) and the next charger on the fastest path itself; the goal counts as a
        charger; 100 when out of range (a full battery). Cached per node within an episode."""
        return self._needs()[:2]

    def need_goal(self) -> float:
        """SoC (%) needed to reach the goal along the fastest path from here (100 when out of range)."""
        return self._needs()[2]

    def _needs(self) -> tuple[float, float, float]:
        """``(need_near_pct, need_path_pct, need_goal_pct)`` of :meth:`need_ahead` / :meth:`need_goal`, cached."""
        hit = self._need_cache.get(self.node)
        if hit is not None:
            return hit
        tb = self.tables
        self._unvisited_chargers()
        kwh = first_target_kwh(tb.indptr, tb.indices, tb.edge_time_h, tb.edge_energy_kwh, self._reduced(),
                               int(self.node), self._chg_target, float(tb.battery_kwh), NEED_DETOUR_H, *self._ws)
        need_chg = min(100.0, 100.0 * max(0.0, kwh) / tb.battery_kwh) if np.isfinite(kwh) else 100.0
        need_path, need_goal = need_ahead_pct(tb.indptr, tb.indices, tb.edge_time_h, tb.edge_energy_kwh, self.t2g,
                                              tb.is_charger, int(self.node), int(self.goal), float(tb.battery_kwh),
                                              100.0)
        out = (float(need_chg), float(need_path), float(need_goal))
        self._need_cache[self.node] = out
        return out

    def _unvisited_chargers(self) -> np.ndarray:
        """(N,) bool, built once per episode and kept up to date by :meth:`_visit`: chargers not visited yet, and
        the goal (it ends a leg like a charger); also allocates the charge-need search's workspace."""
        if self._chg_target is None:
            tb = self.tables
            self._chg_target = tb.is_charger.copy()
            self._chg_target[list(self.visits)] = False
            self._chg_target[self.goal] = True  # the goal ends a leg like a charger
            n = tb.n_nodes
            if self._ws is None or self._ws[0].shape[0] != n:
                self._ws = (np.full(n, np.inf), np.full(n, np.inf), np.full(n, np.inf), np.zeros(n, np.int64))
        return self._chg_target

    def _reduced(self) -> np.ndarray:
        """(E,) reduced edge times ``max(0, w + T(v) - T(u))`` of this episode's goal (``T`` = ``t2g``, 1000 h
        beyond the bounded search), built once per episode (:func:`vega_core.rl.features.reduced_times`)."""
        if self._reduced_w is None:
            tb = self.tables
            self._reduced_w = reduced_times(tb.indptr, tb.indices, tb.edge_time_h, self.t2g)
        return self._reduced_w

    def _visit(self, node: int) -> None:
        self.visits[node] = self.visits.get(node, 0) + 1
        if self._chg_target is not None and self._chg_target[node]:
            self._chg_target[node] = False
            self._need_cache.clear()  # a charger became visited: the macro's choice may change

    def _obs(self) -> np.ndarray:
        nn = npth = None
        if self.need_features:
            nn, npth = self.need_ahead()
        return raw_observation(self.tables, self.node, self.goal, self.soc, self.d0, self.energy_kwh, self.dist_km,
                               self.stage, self.t, self.n_max, self.session_start_soc, self.cand_dists,
                               self.cand_count, cap_pct=self.plan_options.charge_cap_pct,
                               need_next_pct=nn, need_path_pct=npth,
                               extension=self._extension() if self.observation == "vehicle" else None)

    def _info(self) -> dict:
        return {"node": self.node, "goal": self.goal, "soc_pct": self.soc, "t": self.t, "n_max": self.n_max,
                "time_h": self.time_h, "dist_goal_km": self.d_t}

    def _log(self, action: str, node: int, edge: int, energy: float, dt_h: float) -> None:
        if self.record:
            self.history.append(StepRecord(action, node, edge, energy, dt_h, self.soc))
