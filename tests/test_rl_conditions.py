"""Issue 15: one policy for every car. The 'vehicle' observation, randomised training conditions (library cars,
reserves), the arrival check near the goal, warm starts and the vector environments (worker processes).
Real `fr` graph and the real vehicle library."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from vega_core.energy.physics import segment_energy_kwh
from vega_core.planners.simulate import charging_table
from vega_core.planners.trip import PlanOptions
from vega_core.rl.conditions import HELD_OUT, Conditions, VehicleContext, training_vehicles
from vega_core.rl.env import EVRoutingEnv, env_kwargs
from vega_core.rl.features import (
    CHARGE_ACTION,
    OBS_DIM,
    OBS_SETS,
    VEHICLE_OBS_NAMES,
    GraphTables,
    normalise,
    obs_dim,
    vehicle_features,
)
from vega_core.rl.policy import MaskedPolicy, NumpyActor
from vega_core.rl.vector import VecEnv
from vega_core.vehicles.load import load_vehicle

VP = load_vehicle("model3-pino")
EXT = env_kwargs("extended-need")


@pytest.fixture(scope="module")
def fr(graph_fr_tesla):
    """The folded Tesla-only France graph (the policy's measurements of issue 15 were made on it)."""
    from vega_core.rl.policy_planner import folded_view

    g = folded_view(graph_fr_tesla, VP, PlanOptions()).graph
    return g, GraphTables.build(g, VP)


@pytest.fixture(scope="module")
def cars():
    return training_vehicles("library:4")


def test_observation_sets_and_vehicle_features():
    assert obs_dim("table2") == OBS_DIM == 26 and obs_dim("vehicle") == 32
    assert OBS_SETS["vehicle"][26:] == VEHICLE_OBS_NAMES and len(set(OBS_SETS["vehicle"])) == 32
    with pytest.raises(ValueError, match="observation set"):
        obs_dim("nope")
    f = vehicle_features(VP)
    assert f.shape == (4,)
    kwh_100 = 100 * float(segment_energy_kwh(VP, 1.0, 100.0))
    assert f[0] == pytest.approx(kwh_100) and 10 < f[0] < 25  # kWh/100 km at 100 km/h on a flat road
    assert f[1] == pytest.approx(VP.battery_kwh / (kwh_100 / 100)) and f[2] == VP.battery_kwh
    assert 15 < f[3] < 60  # minutes 10 -> 80 %
    # a slower DC maximum makes the 10-80 % minutes longer, nothing else
    from dataclasses import replace

    slow = vehicle_features(replace(VP, dc_max_kw=50.0))
    assert slow[3] > f[3] + 10 and np.allclose(slow[:3], f[:3])


def test_training_vehicles_spread_and_held_out(cars):
    assert len(cars) == 4 and len({c.name for c in cars}) == 4
    assert not any(h in c.name.lower() for c in cars for h in HELD_OUT)
    cons = [vehicle_features(c)[0] for c in cars]
    assert cons == sorted(cons)
    from vega_core.vehicles.library import catalog

    pool = [vehicle_features(e.vehicle)[0] for e in catalog() if not e.shipped
            and not any(h in e.name.lower() for h in HELD_OUT) and "market" not in e.info]  # (EPA road load)
    assert cons[0] == pytest.approx(min(pool)) and cons[-1] == pytest.approx(max(pool))  # the extremes are in
    assert [c.name for c in training_vehicles("model3-pino, model3-factory")] == [
        load_vehicle("model3-pino").name, load_vehicle("model3-factory").name]
    for bad in ("library:x", "library:0", "library:100000", ""):
        with pytest.raises(ValueError):
            training_vehicles(bad)


def test_tables_for_vehicle_share_topology(fr, cars):
    g, tb = fr
    other = tb.for_vehicle(g, cars[-1])
    fresh = GraphTables.build(g, cars[-1])
    assert other.nbr is tb.nbr and other.indptr is tb.indptr and other.battery_kwh == cars[-1].battery_kwh
    np.testing.assert_array_equal(other.edge_energy_kwh, fresh.edge_energy_kwh)
    np.testing.assert_array_equal(other.edge_peak_kwh, fresh.edge_peak_kwh)
    assert not np.array_equal(other.edge_energy_kwh, tb.edge_energy_kwh)


def _charger_start(tb):
    return int(tb.charger_nodes[0])


def test_vehicle_observation_slots(fr):
    g, tb = fr
    opts = PlanOptions(reserve_pct=12.0, arrive_pct=12.0)
    with pytest.raises(ValueError, match="vehicle_obs"):
        EVRoutingEnv(tb, options=opts, observation="vehicle", **EXT)
    env = EVRoutingEnv(tb, options=opts, observation="vehicle", vehicle_obs=vehicle_features(VP),
                       site_charging=charging_table(g, VP, opts), **EXT)
    c = _charger_start(tb)
    goal = int(tb.giant[len(tb.giant) // 2])
    obs, _ = env.reset(options={"start": c, "goal": goal, "soc": 40.0})
    assert obs.shape == (32,) and env.observation_space.shape == (32,)
    np.testing.assert_allclose(obs[26:30], vehicle_features(VP))
    want = env.site_charging.charge_time_min(c, 40.0, 45.0)
    assert obs[30] == pytest.approx(want) and obs[30] > 0 and obs[31] == 12.0
    # the first 26 slots are those of the Table II observation
    plain = EVRoutingEnv(tb, options=opts, site_charging=charging_table(g, VP, opts), **EXT)
    o2, _ = plain.reset(options={"start": c, "goal": goal, "soc": 40.0})
    np.testing.assert_allclose(obs[:26], o2)
    y = normalise(np.stack([obs, obs]))
    assert y.shape == (2, 32) and np.all(np.isfinite(y))
    off = int(np.flatnonzero(~tb.is_charger & tb.giant_mask)[0])
    o3, _ = env.reset(options={"start": off, "goal": goal, "soc": 40.0})
    assert o3[30] == 0.0


def test_conditions_draw_cars_and_reserves(fr, cars):
    g, tb = fr
    from vega_core.rl.curriculum import Curriculum, PairSampler

    opts = PlanOptions()
    ctxs = tuple(VehicleContext.build(g, v, opts, base=tb) for v in cars)
    cond = Conditions(ctxs, (5.0, 15.0))
    with pytest.raises(ValueError):
        Conditions((), (0, 10))
    with pytest.raises(ValueError):
        Conditions(ctxs, (10.0, 5.0))
    cur = Curriculum()
    cur.stage = 3
    env = EVRoutingEnv(tb, options=opts, sampler=cur.make_sampler(PairSampler(tb)), conditions=cond,
                       start_soc_range=(10.0, 90.0), observation="vehicle", **EXT)
    seen = set()
    for i in range(30):
        obs, _ = env.reset(seed=i)
        r = env.plan_options.reserve_pct
        assert 5.0 <= r <= 15.0 and env.plan_options.arrive_pct == r and env.reserve_pct == r
        assert env.soc >= r + 10.0 - 1e-9  # the start is at least 10 points above the drawn reserve
        k = [c.name for c in ctxs].index(env.vehicle_name)
        assert env.tables is ctxs[k].tables and env.site_charging is ctxs[k].site_charging
        np.testing.assert_allclose(obs[26:30], ctxs[k].features)
        assert obs[31] == r
        seen.add(env.vehicle_name)
    assert len(seen) == 4
    # an explicit reset keeps the environment's own car and options (deployment)
    env2 = EVRoutingEnv(tb, options=opts, conditions=cond, observation="vehicle", **EXT)
    with pytest.raises(ValueError, match="vehicle_obs"):
        env2.reset(options={"start": int(tb.giant[0]), "goal": int(tb.giant[5]), "soc": 50.0})
    env2.vehicle_obs = vehicle_features(VP)
    env2.reset(options={"start": int(tb.giant[0]), "goal": int(tb.giant[5]), "soc": 50.0})
    assert env2.vehicle_name == "" and env2.plan_options.reserve_pct == opts.reserve_pct


def test_episode_does_not_end_near_goal_without_the_charge_for_the_last_km(fr):
    """Bug of issue 15 (jp pair 5): the episode ended within 5 km of the goal although the last few km took the
    SoC below the arrival minimum; the deployed trip then arrived at 9.2 % against 10 %."""
    g, tb = fr
    opts = PlanOptions()
    env = EVRoutingEnv(tb, options=opts, site_charging=charging_table(g, VP, opts), **EXT)
    # a goal ~4 km away by road from a start: find a pair with D_t < 5 km and a real drive between them
    rng = np.random.default_rng(0)
    for _ in range(2000):
        s = int(rng.choice(tb.giant))
        nb = tb.nbr[s, :tb.degree[s]]
        t = int(nb[np.argmax(tb.dist_km(nb, s))]) if nb.size else -1
        if t >= 0 and 1.0 < tb.dist_km(t, s) < 5.0 and tb.giant_mask[t]:
            break
    env.reset(options={"start": s, "goal": t, "soc": 60.0})
    need = env.need_goal()
    assert need > 0
    assert env.arrival_ok()
    env.reset(options={"start": s, "goal": t, "soc": opts.arrive_floor_pct + need / 2})
    assert not env.arrival_ok()
    # a step that stays near the goal does not end the episode as "arrived" while the charge is missing
    a = int(np.flatnonzero(env.action_masks()[:CHARGE_ACTION])[0])
    _, _, term, _, info = env.step(a)
    if env.d_t < 5.0 and not env.arrival_ok():
        assert not info["arrived"]


def _vec_trace(g, tb, cars, workers: int, steps: int = 60):
    from vega_core.rl.curriculum import Curriculum, PairSampler

    opts = PlanOptions()
    ctxs = tuple(VehicleContext.build(g, v, opts, base=tb) for v in cars[:2])
    cond = Conditions(ctxs)
    cur = Curriculum()
    sampler = cur.make_sampler(PairSampler(tb))

    def make(i):
        return EVRoutingEnv(tb, options=opts, sampler=sampler, conditions=cond, start_soc_range=(20.0, 90.0),
                            observation="vehicle", **EXT)

    rng = np.random.default_rng(3)
    out = []
    with VecEnv(make, 4, workers) as vec:
        obs, masks = vec.reset([10, 11, 12, 13])
        for k in range(steps):
            acts = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
            obs, masks, rew, done, ended = vec.step(acts, stage=1 + k // 20)
            out.append((obs.copy(), masks.copy(), rew.copy(), done.copy(), [e["vehicle"] for e in ended]))
        states = vec.rng_states()
        t = vec.timing()
    return out, states, t


def test_vector_env_workers_give_the_same_episodes(fr, cars):
    g, tb = fr
    a, sa, ta = _vec_trace(g, tb, cars, 0)
    b, sb, tb_ = _vec_trace(g, tb, cars, 2)
    for (o1, m1, r1, d1, e1), (o2, m2, r2, d2, e2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(m1, m2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert e1 == e2
    assert sa == sb and any(x[3].any() for x in a)  # some episodes ended (and were reset) on the way
    assert ta["steps"] == tb_["steps"] == 240 and tb_["step_s"] > 0


def test_vector_env_worker_failure_is_raised():
    def bad(i):
        raise RuntimeError("no graph here")

    with pytest.raises(RuntimeError, match="no graph here"):
        VecEnv(bad, 2, workers=2)
    with pytest.raises(ValueError):
        VecEnv(bad, 0)


def test_widened_policy_acts_as_the_original(tmp_path):
    torch.manual_seed(0)
    src = MaskedPolicy(16)
    wide = MaskedPolicy.widened_from(src, 32)
    x = torch.randn(7, 26)
    ext = torch.randn(7, 6)
    m = torch.ones(7, 9, dtype=torch.bool)
    with torch.no_grad():
        torch.testing.assert_close(src.masked_logits(x, m), wide.masked_logits(torch.cat([x, ext], 1), m))
        torch.testing.assert_close(src.get_value(x), wide.get_value(torch.cat([x, ext], 1)))
    with pytest.raises(ValueError):
        MaskedPolicy.widened_from(wide, 26)
    with pytest.raises(ValueError, match="input width"):
        MaskedPolicy(16, 30)
    p = wide.save(tmp_path / "w.pt", meta={"args": {"observation": "vehicle"}})
    doc = json.loads(p.with_suffix(".json").read_text())
    assert doc["obs_dim"] == 32
    back, meta = MaskedPolicy.load(p)
    assert back.obs_dim == 32 and meta["args"]["observation"] == "vehicle"
    a = NumpyActor(back)
    xx = np.concatenate([x.numpy(), ext.numpy()], 1)[0]
    assert a.act(xx, np.ones(9, bool)) == int(torch.argmax(src.masked_logits(x[:1], m[:1])))


def test_realistic_training_tiny_with_workers_and_planner(tmp_path, fr, graph_fr, monkeypatch):
    """A tiny run with every issue-15 option (library cars, drawn reserves, 'vehicle' observation, warm start,
    2 worker processes) trains, records the cars, and the planner rolls the 32-input policy out."""
    from vega_core.rl.args import make_args
    from vega_core.rl.ppo import train

    g, _ = fr
    src = MaskedPolicy(32)
    src.save(tmp_path / "src.pt", meta={"args": {"action_set": "extended-need"}})
    args = make_args("tiny", observation="vehicle", vehicles="library:3", workers=2, setting="default",
                     init_policy=str(tmp_path / "src.pt"), out=str(tmp_path / "p.pt"),
                     checkpoint=str(tmp_path / "c.ckpt"))
    s = train(args, graph=graph_fr)
    assert len(s["vehicles"]) == 3 and s["init_policy"].endswith("src.pt") and "teacher" not in s
    pol, meta = MaskedPolicy.load(s["out"])
    assert pol.obs_dim == 32 and meta["args"]["observation"] == "vehicle"
    # warm start mismatches are refused
    with pytest.raises(ValueError, match="hidden"):
        train(make_args("tiny", init_policy=str(tmp_path / "src.pt"), hidden=64, out=str(tmp_path / "x.pt")),
              graph=graph_fr)
    from vega_core.planners.registry import get_planner

    monkeypatch.setenv("VEGA_POLICY", s["out"])
    a, _ = graph_fr.nearest_node(48.8566, 2.3522)
    b, _ = graph_fr.nearest_node(48.0, 2.0)
    for vehicle in (VP, load_vehicle("bolt ev")):
        trip = get_planner("vega").fn(graph_fr, a, b, vehicle, PlanOptions())
        assert trip.steps and trip.options["decisions"] > 0


def test_reduced_times_kernel_matches_the_formula(fr):
    from vega_core.rl.features import reduced_times

    _, tb = fr
    goal = int(tb.giant[len(tb.giant) // 3])
    t2g = tb.time_to_goal(goal, stop_node=int(tb.giant[0]), stop_factor=1.5)
    assert np.isinf(t2g).any() and np.isfinite(t2g).any()
    t = np.where(np.isfinite(t2g), t2g, 1e3)
    want = np.maximum(tb.edge_time_h + t[tb.indices] - t[tb.edge_src], 0.0)
    np.testing.assert_array_equal(reduced_times(tb.indptr, tb.indices, tb.edge_time_h, t2g), want)


def test_loop_guard_repeat_breaks_a_two_node_cycle():
    """Bug of issue 15 (tuning pair 25): the greedy roll-out swapped two nodes until N_max. With
    ``loop_guard="repeat"`` the least-visited rule acts at a node reached 3 times, and only there."""
    from test_rl_env import hand_graph

    g = hand_graph()
    tb = GraphTables.build(g, VP)
    env = EVRoutingEnv(tb, options=PlanOptions.paper(), loop_guard="repeat")
    env.reset(options={"start": 0, "goal": 5, "soc": 80.0})

    def slot_to(node):
        return int(np.flatnonzero(env.cand_nodes == node)[0])

    path = [1, 0, 1, 0]
    for v in path:  # 0 -> 1 -> 0 -> 1 -> 0: every move still allowed (no node reached 3 times yet)
        m = env.action_masks()
        assert m[slot_to(v)]
        env.step(slot_to(v))
    env.step(slot_to(1))  # node 1 reached the 3rd time
    m = env.action_masks()
    assert not m[slot_to(0)] and m[slot_to(2)] and m[slot_to(4)]  # back to the twice-visited node 0 is masked
    with pytest.raises(ValueError, match="loop guard"):
        EVRoutingEnv(tb, loop_guard="sometimes")


def test_depletion_message_names_the_floor_the_policy_keeps(graph_fr_tesla):
    """The deployed floor is the reserve plus the longest folded access leg; the message says so instead of
    printing a SoC above the reserve as if it were below it (on the Tesla list: with every network the longest leg
    is longer, the floor 15.3 %)."""
    from vega_core.planners.registry import get_planner

    graph_fr = graph_fr_tesla
    a, _ = graph_fr.nearest_node(48.8566, 2.3522)
    b, _ = graph_fr.nearest_node(43.6047, 1.4442)
    trip = get_planner("vega-raw").fn(graph_fr, a, b, VP, PlanOptions(initial_soc_pct=11.0))
    assert not trip.feasible and "ran the battery down" in trip.reason  # 11 % is below fr's 10.9 % floor soon
    assert "its floor 10.9 %" in trip.reason and "10 % reserve plus the longest station access leg" in trip.reason
