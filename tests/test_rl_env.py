"""The VEGA MDP: observation definitions (Table II), masks, physics identity, termination; real `fr` graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vega_core.energy.physics import DEFAULT_CHARGING_CURVE, segment_energy_kwh
from vega_core.geo import haversine_km
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.simulate import edge_model
from vega_core.planners.synthetic import from_edges
from vega_core.planners.trip import PlanOptions
from vega_core.rl.env import EVRoutingEnv
from vega_core.rl.features import CHARGE_ACTION, IDX, NBR_SLICE, OBS_DIM, OBS_NAMES, GraphTables, normalise
from vega_core.rl.reward import RewardConfig
from vega_core.vehicles.load import load_vehicle

VP = load_vehicle("model3-pino")


def two_way_graph(region: str, lat, lon, pairs, chargers, names) -> RoadGraph:
    """Both directions of every ``(a, b)`` in ``pairs``, haversine lengths, 100 km/h everywhere."""
    lat, lon = np.asarray(lat), np.asarray(lon)
    src = [x for a, b in pairs for x in (a, b)]
    dst = [x for a, b in pairs for x in (b, a)]
    length = haversine_km(lat[src], lon[src], lat[dst], lon[dst])
    return from_edges(region, lat, lon, src, dst, length, np.full(len(src), 100.0), chargers, names)


def hand_graph() -> RoadGraph:
    """Hand-built graph: a west-east chain 0-1-2-3 along lat 45 (0.1 deg steps), a spur 1->4 north,
    node 5 far east (goal). Charger at node 2. Edges both ways, 100 km/h."""
    return two_way_graph("hand", [45.0, 45.0, 45.0, 45.0, 45.1, 45.0], [2.0, 2.1, 2.2, 2.3, 2.1, 3.0],
                         [(0, 1), (1, 2), (2, 3), (1, 4), (3, 5)], [2], ["c2"])


@pytest.fixture(scope="module")
def hand():
    g = hand_graph()
    return g, GraphTables.build(g, VP)


@pytest.fixture(scope="module")
def fr():
    from vega_core.graph import load_region

    g = load_region("fr")
    return g, GraphTables.build(g, VP)


def test_observation_definitions_hand_built(hand):
    g, tb = hand
    env = EVRoutingEnv(tb)
    x, _ = env.reset(options={"start": 1, "goal": 5, "soc": 20.0})
    assert x.shape == (OBS_DIM,) == (26,) and len(OBS_NAMES) == 26
    lat_n = (g.lat_deg - 45.0) / 0.1
    lon_n = (g.lon_deg - 2.0) / 1.0
    d = lambda a, b: float(haversine_km(g.lat_deg[a], g.lon_deg[a], g.lat_deg[b], g.lon_deg[b]))  # noqa: E731
    assert x[IDX["phi_current"]] == pytest.approx(0.5 * (lat_n[1] + lon_n[1]))
    assert x[IDX["phi_goal"]] == pytest.approx(0.5 * (lat_n[5] + lon_n[5]))
    assert x[IDX["dist_goal_km"]] == pytest.approx(d(1, 5))
    assert x[IDX["soc_pct"]] == 20.0
    assert x[IDX["charger_here"]] == 0.0
    assert x[IDX["progress"]] == pytest.approx(0.0)
    assert x[IDX["e_avg_kwh_per_km"]] == 0.0  # t = 0
    assert (x[IDX["critical_flag"]], x[IDX["low_flag"]]) == (0.0, 1.0)  # 15 <= 20 < 25
    assert x[IDX["near_goal_flag"]] == 0.0
    assert x[IDX["dist_charger_km"]] == pytest.approx(d(1, 2))
    assert x[IDX["near_charger_flag"]] == float(d(1, 2) < 3.0)
    assert x[IDX["charge_steps_remaining"]] == 12  # ceil(60 / 5)
    # node 1 has neighbours 0, 2, 4: ranked by distance to goal 5, padded with D_t
    nb = sorted([d(0, 5), d(2, 5), d(4, 5)])
    np.testing.assert_allclose(x[NBR_SLICE], nb + [d(1, 5)] * 5)
    assert x[IDX["neighbour_count"]] == 3
    assert x[IDX["curriculum_stage"]] >= 1
    assert x[IDX["episode_progress"]] == 0.0
    assert x[IDX["session_start_soc_pct"]] == 20.0
    assert x[IDX["soc_margin_pct"]] == 5.0
    # after one move east (slot 0 = node 2): E_avg, progress, t/N_max, charger flag
    x1, *_ = env.step(0)
    assert env.node == 2
    e = float(segment_energy_kwh(VP, d(1, 2), 100.0))
    assert x1[IDX["e_avg_kwh_per_km"]] == pytest.approx(e / d(1, 2))
    assert x1[IDX["progress"]] == pytest.approx(1 - d(2, 5) / d(1, 5))
    assert x1[IDX["charger_here"]] == 1.0 and x1[IDX["dist_charger_km"]] == 0.0
    assert x1[IDX["near_charger_flag"]] == 1.0
    assert x1[IDX["episode_progress"]] == pytest.approx(1 / env.n_max)
    # soc margin is clipped at 0 and critical flag set below 15 %
    env.reset(options={"start": 1, "goal": 5, "soc": 10.0})
    x2 = env._obs()
    assert (x2[IDX["critical_flag"]], x2[IDX["low_flag"]], x2[IDX["soc_margin_pct"]]) == (1.0, 0.0, 0.0)
    assert normalise(x2).shape == (26,) and normalise(x2).dtype == np.float32


def test_masks_and_charging_physics(hand):
    g, tb = hand
    env = EVRoutingEnv(tb, record=True, options=PlanOptions.paper())  # no per-stop overhead: curve time only
    env.reset(options={"start": 2, "goal": 5, "soc": 42.0})
    m = env.action_masks()
    assert m.shape == (9,)
    assert m[:2].all() and not m[2:8].any()  # node 2 has two neighbours; padded slots masked
    assert m[CHARGE_ACTION]  # at a charger below the cap
    _, r, term, trunc, info = env.step(CHARGE_ACTION)
    assert env.soc == 47.0
    assert env.time_h == pytest.approx(DEFAULT_CHARGING_CURVE.charge_time_min(42.0, 47.0) / 60.0)
    for _ in range(7):  # 47 -> 52 -> ... -> 77 -> 80 (capped)
        env.step(CHARGE_ACTION)
    assert env.soc == 80.0 and not env.action_masks()[CHARGE_ACTION]  # capped
    assert env.time_h == pytest.approx(DEFAULT_CHARGING_CURVE.charge_time_min(42.0, 80.0) / 60.0)
    assert env._obs()[IDX["charge_steps_remaining"]] == 0
    assert env._obs()[IDX["session_start_soc_pct"]] == 42.0
    # charge away from a charger is masked and a no-op with the invalid penalty
    env.reset(options={"start": 1, "goal": 5, "soc": 50.0})
    assert not env.action_masks()[CHARGE_ACTION]
    _, r, *_ , info = env.step(CHARGE_ACTION)
    assert info["invalid"] and env.soc == 50.0 and env.node == 1 and env.t == 1
    assert info["reward_parts"]["chg"] == -RewardConfig().invalid_charge_penalty
    # the defaults add the 5 min per-stop overhead once, on the first charge action of a stop
    env = EVRoutingEnv(tb, record=True)
    assert env.plan_options == PlanOptions()
    env.reset(options={"start": 2, "goal": 5, "soc": 42.0})
    env.step(CHARGE_ACTION)
    env.step(CHARGE_ACTION)
    assert env.soc == 52.0
    overhead_h = PlanOptions().stop_overhead_min / 60.0
    assert env.time_h == pytest.approx(DEFAULT_CHARGING_CURVE.charge_time_min(42.0, 52.0) / 60.0 + overhead_h)


def test_move_soc_and_time_match_energy_model(fr):
    g, tb = fr
    rng = np.random.default_rng(0)
    env = EVRoutingEnv(tb, record=True)
    start = int(tb.giant[rng.integers(tb.giant.size)])
    goal = int(tb.giant[rng.integers(tb.giant.size)])
    env.reset(options={"start": start, "goal": goal, "soc": 80.0})
    soc, t_h = 80.0, 0.0
    for _ in range(30):
        m = env.action_masks()
        a = int(rng.choice(np.flatnonzero(m[:8])))
        u = env.node
        _, _, term, trunc, _ = env.step(a)
        e = env.history[-1].edge
        assert g.indices[e] == env.node and g.indptr[u] <= e < g.indptr[u + 1]
        soc = min(100.0, soc - float(edge_model(g, VP).dsoc_pct[e]))  # the planners' edge model (terrain)
        t_h += float(g.length_km[e] / g.speed_kmh[e])
        assert env.soc == pytest.approx(soc, abs=1e-9)
        assert env.time_h == pytest.approx(t_h, abs=1e-12)
        if term or trunc:
            break


def test_real_graph_candidates_ranked_and_padded(fr):
    g, tb = fr
    env = EVRoutingEnv(tb)
    for node in tb.giant[:200]:
        goal = int(tb.giant[-1])
        x, _ = env.reset(options={"start": int(node), "goal": goal, "soc": 50.0})
        d = x[NBR_SLICE]
        c = int(x[IDX["neighbour_count"]])
        assert c == min(8, int(tb.degree[node]))
        assert np.all(np.diff(d[:c]) >= 0)
        np.testing.assert_allclose(d[c:], x[IDX["dist_goal_km"]])
        assert set(env.cand_nodes[:c]) <= set(g.indices[g.indptr[node]:g.indptr[node + 1]].tolist())
        m = env.action_masks()
        assert m[:8].sum() == c
        assert m[CHARGE_ACTION] == bool(tb.is_charger[node])


def test_termination_arrival_depletion_timeout(hand):
    g, tb = hand
    env = EVRoutingEnv(tb)
    # arrival: goal within 5 km after the move (node 3 -> 5 is far; use goal 3 from node 2: 7.9 km, then arrive)
    env.reset(options={"start": 1, "goal": 3, "soc": 80.0})
    _, r, term, trunc, info = env.step(0)  # 1 -> 2 (7.9 km from 3: not yet)
    assert not term
    _, r, term, trunc, info = env.step(0)  # 2 -> 3
    assert term and info["arrived"] and not trunc and r > 900  # +1000 arrival bonus
    # depletion: start nearly empty
    env.reset(options={"start": 3, "goal": 0, "soc": 0.5})
    _, r, term, trunc, info = env.step(int(np.flatnonzero(env.cand_nodes == 5)[0]))  # 3 -> 5 is ~55 km
    assert term and info["depleted"] and env.soc <= 0
    assert info["reward_parts"]["term"] == -RewardConfig().depletion_penalty
    # timeout: N_max scales with D_0 / median edge; invalid (no-op) charge attempts never arrive
    env.reset(options={"start": 0, "goal": 5, "soc": 80.0})
    n = env.n_max
    assert n == tb.n_max(env.d0)
    assert n >= math.ceil(3.0 * env.d0 / tb.median_edge_km)
    done = False
    while not done:
        _, r, term, trunc, info = env.step(CHARGE_ACTION)
        done = term or trunc
    assert trunc and not term and env.t == n
    assert info["reward_parts"]["term"] == -RewardConfig().timeout_penalty and env.soc == 80.0


def test_deployment_masks(hand):
    g, tb = hand
    env = EVRoutingEnv(tb, feasibility_mask=True, options=PlanOptions.paper())  # reserve 0
    env.reset(options={"start": 3, "goal": 0, "soc": 5.0})
    m = env.action_masks()
    slot5 = int(np.flatnonzero(env.cand_nodes == 5)[0])
    slot2 = int(np.flatnonzero(env.cand_nodes == 2)[0])
    assert not m[slot5] and m[slot2]  # 55 km edge would deplete; 7.9 km edge is fine
    env = EVRoutingEnv(tb, feasibility_mask=True)  # the defaults: the same 5 % above the 10 % reserve
    env.reset(options={"start": 3, "goal": 0, "soc": PlanOptions().reserve_pct + 5.0})
    m = env.action_masks()
    assert not m[slot5] and m[slot2]
    env = EVRoutingEnv(tb, loop_guard="visited")
    env.reset(options={"start": 1, "goal": 5, "soc": 80.0})
    env.step(int(np.flatnonzero(env.cand_nodes == 0)[0]))  # 1 -> 0
    env.step(0)  # 0 -> 1 (only neighbour)
    m = env.action_masks()
    assert not m[int(np.flatnonzero(env.cand_nodes == 0)[0])]  # 0 already visited, 2 and 4 not
    with pytest.raises(ValueError, match="loop guard"):
        EVRoutingEnv(tb, loop_guard="nope")
    # top-up guard: no new stop at or above the threshold; an ongoing session may continue
    env = EVRoutingEnv(tb, topup_guard_pct=50.0)
    env.reset(options={"start": 2, "goal": 5, "soc": 55.0})
    assert not env.action_masks()[CHARGE_ACTION]
    env.reset(options={"start": 2, "goal": 5, "soc": 45.0})
    assert env.action_masks()[CHARGE_ACTION]
    env.step(CHARGE_ACTION)
    env.step(CHARGE_ACTION)  # 55 %: still in the session
    assert env.soc == 55.0 and env.action_masks()[CHARGE_ACTION]
    # need-aware top-up guard: a new stop above the threshold is allowed when the SoC above the reserve does not
    # reach the nearest charger ahead (here the goal, ~9 % away), still masked when it does
    from vega_core.rl.env import env_kwargs

    for reserve, allowed in ((0.0, False), (50.0, True)):
        env = EVRoutingEnv(tb, topup_guard_pct=50.0, topup_need=True, options=PlanOptions.paper(reserve_pct=reserve),
                           **env_kwargs("extended-need"))
        env.reset(options={"start": 2, "goal": 5, "soc": 55.0})
        assert 5.0 < env.need_ahead()[0] < 50.0
        assert env.action_masks()[CHARGE_ACTION] == allowed


def test_extended_action_set_network_ranking_and_macro(fr):
    from scipy.sparse.csgraph import dijkstra

    g, tb = fr
    env = EVRoutingEnv(tb, ranking="network", charge_macro=True, record=True)
    rng = np.random.default_rng(3)
    start = int(tb.giant[rng.integers(tb.giant.size)])
    goal = int(tb.giant[rng.integers(tb.giant.size)])
    x, _ = env.reset(options={"start": start, "goal": goal, "soc": 60.0})
    t2g = dijkstra(tb.time_csr().T.tocsr(), indices=goal)
    via = [t2g[v] + tb.edge_time_h[e] for v, e in zip(env.cand_nodes, env.cand_edges, strict=False) if e >= 0]
    assert via == sorted(via) and via[0] == pytest.approx(t2g[start])  # slot 0 is on a fastest path
    assert x[NBR_SLICE][0] == pytest.approx(x[IDX["dist_goal_km"]])
    if not tb.is_charger[start]:
        assert env.action_masks()[CHARGE_ACTION]
        soc0 = env.soc
        env.step(CHARGE_ACTION)  # drive to a charger
        assert tb.is_charger[env.node]
        used = sum(r.energy_kwh for r in env.history)
        assert env.soc == pytest.approx(soc0 - 100 * used / VP.battery_kwh)
        assert env.time_h == pytest.approx(sum(r.dt_h for r in env.history))


def test_extended_need_features(hand, fr):
    """"extended-need": slot 12 = charge steps to the nearest charger ahead, slot 25 = SoC % to the next charger
    on the fastest path (the goal counts as one); exact on the hand graph, consistent on `fr`."""
    from vega_core.rl.env import env_kwargs

    g, tb = hand
    env = EVRoutingEnv(tb, options=PlanOptions.paper(), **env_kwargs("extended-need"))
    x, _ = env.reset(options={"start": 0, "goal": 5, "soc": 60.0})
    e01, e12 = (int(tb.nbr_edge[u, list(tb.nbr[u, :tb.degree[u]]).index(v)]) for u, v in ((0, 1), (1, 2)))
    need = 100.0 * (tb.edge_energy_kwh[e01] + tb.edge_energy_kwh[e12]) / tb.battery_kwh
    assert x[12] == pytest.approx(need / 5.0) and x[25] == pytest.approx(need)
    assert x[IDX["soc_pct"]] == 60.0 and x[IDX["dist_goal_km"]] == pytest.approx(tb.dist_km(0, 5))
    plain = EVRoutingEnv(tb, options=PlanOptions.paper(), **env_kwargs("extended"))
    y, _ = plain.reset(options={"start": 0, "goal": 5, "soc": 60.0})
    keep = [i for i in range(OBS_DIM) if i not in (12, 25)]
    np.testing.assert_allclose(x[keep], y[keep])  # only the two redundant slots change
    env.step(0)
    env.step(0)  # at the charger (node 2): the next "charger" is the goal
    assert env.node == 2
    n1, n2 = env.need_ahead()
    e23, e35 = (int(tb.nbr_edge[u, list(tb.nbr[u, :tb.degree[u]]).index(v)]) for u, v in ((2, 3), (3, 5)))
    to_goal = 100.0 * (tb.edge_energy_kwh[e23] + tb.edge_energy_kwh[e35]) / tb.battery_kwh
    assert n1 == pytest.approx(min(100.0, to_goal)) and n2 == pytest.approx(min(100.0, to_goal))
    with pytest.raises(ValueError, match="network"):
        EVRoutingEnv(tb, ranking="haversine", need_features=True)
    g, tb = fr
    env = EVRoutingEnv(tb, **env_kwargs("extended-need"))
    rng = np.random.default_rng(5)
    for _ in range(3):
        start, goal = (int(tb.giant[rng.integers(tb.giant.size)]) for _ in range(2))
        x, _ = env.reset(options={"start": start, "goal": goal, "soc": 70.0})
        for _ in range(20):
            assert 0.0 <= x[12] * 5.0 <= 100.0 and 0.0 <= x[25] <= 100.0
            x, _, term, trunc, _ = env.step(int(np.flatnonzero(env.action_masks())[0]))
            if term or trunc:
                break


def test_bad_input(hand):
    g, tb = hand
    env = EVRoutingEnv(tb, options=PlanOptions.paper())
    with pytest.raises(ValueError, match="reset"):
        env.reset()
    env.reset(options={"start": 0, "goal": 5})
    with pytest.raises(ValueError, match="action"):
        env.step(9)
    with pytest.raises(ValueError, match="outside"):
        env.reset(options={"start": 0, "goal": 99})


def detour_graph() -> RoadGraph:
    """Chain 0-1-2-3 (lat 45, 0.1 deg steps) to the goal 5 (lon 3.0); node 6 north of the 3-5 leg (lat 45.25) on a
    longer alternative 3-6-5. Chargers at node 1 (behind node 2) and node 6 (closer to the goal, larger detour)."""
    return two_way_graph("detour", [45.0, 45.0, 45.0, 45.0, 45.1, 45.0, 45.25],
                         [2.0, 2.1, 2.2, 2.3, 2.1, 3.0, 2.65],
                         [(0, 1), (1, 2), (2, 3), (1, 4), (3, 5), (3, 6), (6, 5)], [1, 6], ["c1", "c6"])


def test_macro_progress_guard():
    """Macro guard (issue 6): "none" drives to the smallest-detour charger even behind the vehicle; "progress"
    only to chargers closer to the goal in network time (masked no-op when none is in range); "need-progress"
    is "progress" while the SoC reaches the nearest charger ahead / the goal, "none" below that."""
    from vega_core.rl.env import env_kwargs

    tb = GraphTables.build(detour_graph(), VP)

    def edge(u, v):
        return int(tb.nbr_edge[u, list(tb.nbr[u, :tb.degree[u]]).index(v)])

    def macro(guard, soc):  # the paper's reserve 0: ``low`` below is an absolute SoC
        env = EVRoutingEnv(tb, macro_guard=guard, options=PlanOptions.paper(), **env_kwargs("extended"))
        env.reset(options={"start": 2, "goal": 5, "soc": soc})
        assert env.t2g[1] > env.t2g[2] > env.t2g[6]  # charger 1 is behind, charger 6 ahead
        need = env.need_ahead()[0]
        env.step(CHARGE_ACTION)
        return env, need

    assert macro("none", 60.0)[0].node == 1  # smallest detour, but backwards
    assert macro("progress", 60.0)[0].node == 6
    env, need = macro("need-progress", 60.0)
    assert env.node == 6 and 5.0 < need < 60.0  # need: the goal (3 min of detour excludes charger 6)
    to1 = 100.0 * tb.edge_energy_kwh[edge(2, 1)] / VP.battery_kwh
    to6 = 100.0 * (tb.edge_energy_kwh[edge(2, 3)] + tb.edge_energy_kwh[edge(3, 6)]) / VP.battery_kwh
    low = (to1 + to6) / 2.0  # enough for charger 1, not for charger 6 (nor the goal)
    assert low < need
    env, _ = macro("progress", low)
    assert env.node == 2 and not env.action_masks()[CHARGE_ACTION]  # no-op, masked until the vehicle moves
    assert macro("need-progress", low)[0].node == 1  # too low for the leg ahead: back to the charger behind
    with pytest.raises(ValueError, match="macro guard"):
        EVRoutingEnv(tb, macro_guard="nope")
    with pytest.raises(ValueError, match="network"):
        EVRoutingEnv(tb, topup_need=True)


def test_charge_exit_margin_guard(hand, fr):
    """Session-length guard: during a session, charge is masked once the SoC reaches reserve + margin + the need
    to the goal (when that fits under the cap) else to the nearest charger ahead; off (None) the policy decides;
    bad input rejected."""
    from vega_core.rl.env import env_kwargs

    g, tb = hand
    for reserve in (0.0, 10.0):
        env = EVRoutingEnv(tb, charge_exit_margin_pct=5.0, options=PlanOptions.paper(reserve_pct=reserve),
                           **env_kwargs("extended-need"))
        env.reset(options={"start": 2, "goal": 5, "soc": reserve + 2.0})
        need = env.need_goal()
        assert 5.0 < need < 50.0  # node 2 -> goal 5 (~64 km)
        level = env.charge_exit_level_pct()
        assert level == pytest.approx(reserve + 5.0 + need)  # the goal fits under the cap: last stop
        assert env.action_masks()[CHARGE_ACTION]  # not in a session yet: the guard does not start or block stops
        assert env.action_masks()[:8].any()  # not in a session: the policy may also drive on
        while env.action_masks()[CHARGE_ACTION]:
            assert not env.in_session or (env.soc < level and not env.action_masks()[:8].any())  # no early exit
            env.step(CHARGE_ACTION)
        assert env.in_session and level <= env.soc < level + 5.0 + 1e-9
        assert env.action_masks()[:8].any()  # a move stays available
    free = EVRoutingEnv(tb, **env_kwargs("extended-need"))
    free.reset(options={"start": 2, "goal": 5, "soc": 60.0})
    free.step(CHARGE_ACTION)
    assert free.in_session and free.action_masks()[CHARGE_ACTION]  # no guard: the session may go on to the cap
    assert free.charge_exit_level_pct() == np.inf
    # a goal beyond one charge: the level is the need to the nearest charger ahead (above the defaults' 10 %
    # reserve; no site-charging table, so no efficient-stop floor)
    g, tb = fr
    env = EVRoutingEnv(tb, charge_exit_margin_pct=5.0, **env_kwargs("extended-need"))
    assert env.plan_options == PlanOptions() and env.efficient_level_pct() == 0.0
    chargers = np.flatnonzero(tb.is_charger)
    far = next((int(c), int(d)) for c in chargers for d in chargers if tb.dist_km(int(c), int(d)) > 600.0)
    env.reset(options={"start": far[0], "goal": far[1], "soc": 20.0})
    assert 10.0 + 5.0 + env.need_goal() > 80.0
    assert env.charge_exit_level_pct() == pytest.approx(10.0 + 5.0 + env.need_ahead()[0])
    with pytest.raises(ValueError, match="charge_exit_margin_pct"):
        EVRoutingEnv(tb, charge_exit_margin_pct=5.0)  # haversine ranking
    with pytest.raises(ValueError, match="charge_exit_margin_pct"):
        EVRoutingEnv(tb, charge_exit_margin_pct=-1.0, **env_kwargs("extended-need"))


def test_strand_guard_forces_the_macro_when_the_next_charger_is_out_of_reach():
    """Strand guard: away from a charger with less SoC than the nearest charger ahead / the goal needs, only the
    macro is allowed; with enough SoC, or without the guard, moves stay; a failed macro brings the moves back."""
    from vega_core.rl.env import env_kwargs

    tb = GraphTables.build(detour_graph(), VP)
    env = EVRoutingEnv(tb, strand_guard=True, options=PlanOptions.paper(), **env_kwargs("extended-need"))
    env.reset(options={"start": 2, "goal": 5, "soc": 60.0})
    need = env.need_ahead()[0]
    assert env.action_masks()[:8].any() and 60.0 > need  # enough for the leg ahead: the policy drives
    env.reset(options={"start": 2, "goal": 5, "soc": need / 2})
    m = env.action_masks()
    assert m[CHARGE_ACTION] and not m[:8].any()  # out of reach: drive to a charger first
    env.step(CHARGE_ACTION)
    assert tb.is_charger[env.node]
    free = EVRoutingEnv(tb, options=PlanOptions.paper(), **env_kwargs("extended-need"))
    free.reset(options={"start": 2, "goal": 5, "soc": need / 2})
    assert free.action_masks()[:8].any()
    env.reset(options={"start": 2, "goal": 5, "soc": 0.01})  # no charger in range: the macro fails, moves come back
    env.step(CHARGE_ACTION)
    assert env.node == 2 and env.action_masks()[:8].any()
    with pytest.raises(ValueError, match="strand_guard"):
        EVRoutingEnv(tb, strand_guard=True, ranking="network")  # no macro
