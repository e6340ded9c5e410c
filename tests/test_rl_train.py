"""VEGA training: BC teacher data, tiny PPO via the real `vega train` entry point, determinism, save/load."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from vega_core.planners.trip import PlanOptions
from vega_core.rl.features import N_ACTIONS, OBS_DIM, GraphTables, normalise
from vega_core.rl.policy import MaskedPolicy, NumpyActor
from vega_core.vehicles.load import load_vehicle

VP = load_vehicle("model3-pino")


@pytest.fixture(scope="module")
def fr():
    from vega_core.graph import load_region
    from vega_core.rl.stations_view import fold_stations

    # the graph `vega train` uses in the paper setting: the 2022 chargers, stations folded onto the road
    g = fold_stations(load_region("fr", chargers=PlanOptions.paper().chargers)).graph
    return g, GraphTables.build(g, VP)


def _tiny(tmp_path, name, **kw):
    from vega_core.rl.ppo import make_args

    return make_args("tiny", out=str(tmp_path / f"{name}.pt"), checkpoint=str(tmp_path / f"{name}.ckpt"), **kw)


def test_teacher_data_and_bc(fr):
    from vega_core.rl.bc import collect_teacher_data, fastest_path_teacher, train_bc
    from vega_core.rl.curriculum import PairSampler
    from vega_core.rl.env import env_kwargs

    g, tb = fr
    rng = np.random.default_rng(0)
    ps = PairSampler(tb)
    pairs = [ps.sample(rng, d) for d in (25.0, 50.0, 100.0, 200.0)]
    for (a, b), d in zip(pairs, (25.0, 50.0, 100.0, 200.0), strict=True):
        assert tb.giant_mask[a] and tb.giant_mask[b]
        assert 0.8 * d <= tb.dist_km(a, b) <= 1.2 * d
    steps = fastest_path_teacher(g, tb, pairs[0][0], pairs[0][1], PlanOptions.paper())
    assert steps and steps[-1] == ("move", pairs[0][1])
    for teacher in ("path", "astar"):
        for aset in ("paper", "extended", "extended-need"):
            data = collect_teacher_data(g, tb, pairs, PlanOptions.paper(initial_soc_pct=40.0), VP, teacher=teacher,
                                        progress=False, env_kwargs=env_kwargs(aset))
            st = data.stats
            assert st["teacher"] == teacher and st["trips"] == len(pairs)
            assert st["coverage"] == 1.0  # fr has no node with more than 8 out-neighbours
            assert data.obs.shape == (st["samples"], OBS_DIM) and data.masks.shape == (st["samples"], N_ACTIONS)
            assert data.masks[np.arange(len(data.actions)), data.actions].all()  # teacher actions are valid
            if aset != "paper":
                assert st["top1_rate"] > 0.9  # network ranking: the teacher mostly takes slot 0
    pol = MaskedPolicy(32)
    torch.manual_seed(0)
    before = train_bc(pol, data, epochs=0)
    after = train_bc(pol, data, epochs=30, lr=3e-3)
    assert after["bc_loss"] < before["bc_loss"] and after["bc_accuracy"] > 0.8


def test_tiny_training_via_cli_and_planner(tmp_path, fr, monkeypatch):
    from vega_core.cli import main

    out = tmp_path / "cli.pt"
    rrd = tmp_path / "train.rrd"
    rc = main(["train", "--config", "tiny", "--out", str(out), "--checkpoint", str(tmp_path / "cli.ckpt"),
               "--rrd", str(rrd)])
    assert rc == 0 and out.is_file() and rrd.is_file() and rrd.stat().st_size > 0
    hist = json.loads(out.with_suffix(".history.json").read_text())
    assert hist["history"] and {"return_mean", "success_rate", "approx_kl", "entropy"} <= set(hist["history"][-1])
    pol, meta = MaskedPolicy.load(out)
    assert meta["args"]["config"] == "tiny" and meta["teacher"]["coverage"] == 1.0
    # the planner rolls the policy out and returns a re-simulated Trip
    from vega_core.planners.registry import get_planner

    monkeypatch.setenv("VEGA_POLICY", str(out))
    monkeypatch.setenv("VEGA_PAPER_POLICY", str(out))
    g, tb = fr
    s, _ = g.nearest_node(48.8566, 2.3522)
    t, _ = g.nearest_node(48.0, 2.0)
    for name in ("vega", "vega-noexit", "vega-noprogress", "vega-raw", "vega-paper", "vega-paper-guarded"):
        trip = get_planner(name).fn(g, s, t, VP, PlanOptions.paper())
        assert trip.planner == name and trip.steps
        soc = trip.initial_soc_pct
        for st in trip.steps:  # SoC follows the shared energy model
            soc = st.soc_pct if st.action == "charge" else soc - 100 * st.energy_kwh / VP.battery_kwh
            assert st.soc_pct == pytest.approx(soc, abs=1e-6)
        if trip.feasible:
            assert trip.nodes[-1] == t and trip.metrics()["min_soc_pct"] > 0


def test_determinism_and_resume(tmp_path, fr):
    from vega_core.rl.ppo import train

    g, _ = fr
    a1 = train(_tiny(tmp_path, "a"), graph=g)
    a2 = train(_tiny(tmp_path, "b"), graph=g)
    p1, _ = MaskedPolicy.load(a1["out"])
    p2, _ = MaskedPolicy.load(a2["out"])
    for (k, v1), v2 in zip(p1.state_dict().items(), p2.state_dict().values(), strict=True):
        assert torch.equal(v1, v2), k
    c = train(_tiny(tmp_path, "c", seed=7), graph=g)
    p3, _ = MaskedPolicy.load(c["out"])
    assert not torch.equal(p1.actor[0].weight, p3.actor[0].weight)
    # resume: a longer run continues from the checkpoint of the short one
    r = train(_tiny(tmp_path, "a", total_timesteps=2048, resume=True), graph=g)
    assert r["resumed_from_update"] == a1["updates"] and r["updates"] > a1["updates"]


def test_policy_save_load_roundtrip_and_numpy_forward(tmp_path):
    torch.manual_seed(0)
    pol = MaskedPolicy(16)
    path = pol.save(tmp_path / "p.pt", meta={"hello": 1})
    assert not (tmp_path / "p.pt.tmp").exists()
    pol2, meta = MaskedPolicy.load(path)
    assert meta == {"hello": 1}
    x = torch.randn(5, OBS_DIM)
    mask = torch.ones(5, N_ACTIONS, dtype=torch.bool)
    mask[:, 3] = False
    np.testing.assert_allclose(pol.masked_logits(x, mask).detach(), pol2.masked_logits(x, mask).detach())
    act = NumpyActor(pol2)
    lg = pol2.actor(x).detach().numpy()
    np.testing.assert_allclose(act.logits(x.numpy()), lg, rtol=1e-5, atol=1e-6)
    for i in range(5):
        a = act.act(x[i].numpy(), mask[i].numpy())
        assert a != 3 and a == int(np.argmax(np.where(mask[i].numpy(), lg[i], -np.inf)))
    with pytest.raises(FileNotFoundError, match="vega train"):
        MaskedPolicy.load(tmp_path / "missing.pt")
    assert normalise(np.zeros((3, OBS_DIM))).shape == (3, OBS_DIM)


def test_bad_config():
    from vega_core.rl.ppo import make_args

    with pytest.raises(ValueError, match="config"):
        make_args("huge")
    with pytest.raises(ValueError, match="argument"):
        make_args("tiny", nonsense=1)
    with pytest.raises(ValueError, match="action set"):
        from vega_core.rl.env import env_kwargs

        env_kwargs("other")
