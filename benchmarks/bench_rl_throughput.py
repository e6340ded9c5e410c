"""Environment throughput of the PPO trainer (``vega_core/rl/ppo.py::train``): env steps/s for 1, 4, 16 envs.

The "before" measurement of issue 15's faster training. It rebuilds Phase B of :func:`vega_core.rl.ppo.train`
exactly as it runs today: the folded US graph, :class:`~vega_core.rl.env.EVRoutingEnv` with the training
action set, reward, curriculum sampler and start-SoC range of :class:`~vega_core.rl.args.Args`, ``num_envs``
environments stepped one after the other in a Python loop (no gymnasium vector env, one process), the
policy forward batched over the envs (``normalise`` + ``MaskedPolicy.get_action_and_value`` under
``no_grad``), then GAE and the PPO update (``update_epochs`` x ``num_minibatches``, Adam, clip, target KL) on
every ``num_steps`` x ``num_envs`` batch. The loop is copied from ``ppo.py`` with timers around each part:

- ``policy``: ``normalise`` + torch forward + sampling (per rollout step, all envs at once);
- ``env_step``: ``EVRoutingEnv.step`` (per env);
- ``env_reset``: ``EVRoutingEnv.reset`` on episode end (new pair: a bounded backward Dijkstra, ...);
- ``masks``: ``EVRoutingEnv.action_masks`` (per env);
- ``loop``: the rest of the Python rollout loop (buffers, episode bookkeeping);
- ``gae`` and ``update``: per batch.

Steps are environment transitions (decisions: a drive-to-charger macro is one step). ``rollout_steps_per_s``
counts the rollout only; ``steps_per_s`` includes GAE and the update (what training sees). The acting policy
is the shipped one by default (realistic episodes; ``--policy random`` for a fresh network) and the
curriculum stage is fixed per measurement (``--stages``; 7 = the long 300-3000 km stage where training spends
most of its steps).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_rl_throughput.py [--envs 1 4 16] \\
        [--seconds 25] [--stages 7] [--region us] [--out benchmarks/results/rl_throughput.json]

Prints the table; writes JSON (and ``.md`` beside it) only to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PARTS = ("policy", "env_step", "env_reset", "masks", "loop", "gae", "update")


def build(args, graph=None):
    """``(tables, make_env, curriculum)`` as :func:`vega_core.rl.ppo.train` builds them for Phase B."""
    from vega_core.energy.physics import load_vehicle
    from vega_core.planners.simulate import charging_table
    from vega_core.planners.trip import PlanOptions
    from vega_core.rl.curriculum import Curriculum, PairSampler
    from vega_core.rl.env import EVRoutingEnv, env_kwargs
    from vega_core.rl.features import GraphTables
    from vega_core.rl.policy_planner import folded_view
    from vega_core.rl.reward import RewardConfig

    options = PlanOptions.paper(initial_soc_pct=args.initial_soc_pct) if args.setting == "paper" \
        else PlanOptions(initial_soc_pct=args.initial_soc_pct)
    if graph is None:
        from vega_core.graph import load_region

        graph = load_region(args.region, chargers=options.chargers)
    vehicle = load_vehicle(args.vehicle)
    graph = folded_view(graph, vehicle, options).graph
    site_charging = charging_table(graph, vehicle, options)
    tables = GraphTables.build(graph, vehicle)
    reward = RewardConfig.preset(args.reward)
    ekw = env_kwargs(args.action_set)
    soc_range = (min(args.start_soc_min_pct, args.initial_soc_pct), args.initial_soc_pct)
    curriculum = Curriculum(long_max_km=args.long_max_km)
    pairs = PairSampler(tables)

    def make_env():
        return EVRoutingEnv(tables, reward=reward, options=options, sampler=curriculum.make_sampler(pairs),
                            nmax_factor=args.nmax_factor, start_soc_range=soc_range, site_charging=site_charging,
                            **ekw)

    return tables, make_env, curriculum


def measure(args, make_env, curriculum, policy, optimizer, n_envs: int, stage: int, seconds: float,
            warmup_steps: int = 64, update: bool = True) -> dict:
    """Run the PPO loop of ``ppo.py`` with ``n_envs`` envs at curriculum ``stage`` for about ``seconds``."""
    import torch
    from torch import nn

    from vega_core.rl.features import normalise

    curriculum.stage = stage
    envs = [make_env() for _ in range(n_envs)]
    obs_raw, masks = [], []
    for i, e in enumerate(envs):
        o, _ = e.reset(seed=args.seed * 1000 + i)
        obs_raw.append(o)
        masks.append(e.action_masks())
    obs_raw, masks = np.asarray(obs_raw), np.asarray(masks)
    ep_ret = np.zeros(n_envs)
    ep_len = np.zeros(n_envs, dtype=np.int64)
    ep_route: list[list[int]] = [[e.node] for e in envs]
    ep_soc: list[list[float]] = [[e.soc] for e in envs]
    finished: list[dict] = []
    tm = dict.fromkeys(PARTS, 0.0)
    steps = episodes = arrived = batches = 0
    n_steps = args.num_steps * (args.batch_growth if stage == curriculum.n_stages else 1)  # as ppo.py
    t_begin = cpu_begin = None
    warm = True
    while True:
        b_obs = np.zeros((n_steps, n_envs, 26), np.float32)
        b_mask = np.zeros((n_steps, n_envs, 9), bool)
        b_act = np.zeros((n_steps, n_envs), np.int64)
        b_logp = np.zeros((n_steps, n_envs), np.float32)
        b_rew = np.zeros((n_steps, n_envs), np.float32)
        b_done = np.zeros((n_steps, n_envs), np.float32)
        b_val = np.zeros((n_steps, n_envs), np.float32)
        next_done = np.zeros(n_envs, np.float32)
        for step in range(n_steps):
            if warm and step * n_envs >= warmup_steps:  # numba kernels loaded, first resets done
                warm = False
                tm = dict.fromkeys(PARTS, 0.0)
                steps = episodes = arrived = 0
                t_begin = time.perf_counter()
                cpu_begin = time.process_time()
            t0 = time.perf_counter()
            x = normalise(obs_raw)
            b_obs[step], b_mask[step], b_done[step] = x, masks, next_done
            with torch.no_grad():
                a, logp, _, v = policy.get_action_and_value(torch.from_numpy(x), torch.from_numpy(masks))
            a = a.numpy()
            b_act[step], b_logp[step], b_val[step] = a, logp.numpy(), v.numpy()
            t1 = time.perf_counter()
            tm["policy"] += t1 - t0
            for i, e in enumerate(envs):
                ta = time.perf_counter()
                o, r, term, trunc, info = e.step(int(a[i]))
                tm["env_step"] += time.perf_counter() - ta
                ep_ret[i] += r
                ep_len[i] += 1
                b_rew[step, i] = r * args.reward_scale
                if len(ep_route[i]) < 20000:
                    ep_route[i].append(e.node)
                    ep_soc[i].append(e.soc)
                done = term or trunc
                next_done[i] = float(done)
                if done:
                    episodes += 1
                    arrived += bool(info["arrived"])
                    finished.append({"return": ep_ret[i], "length": int(ep_len[i]), "success": info["arrived"],
                                     "depleted": info["depleted"], "stage": e.stage, "d0": e.d0,
                                     "route": ep_route[i], "soc": ep_soc[i]})
                    ep_ret[i], ep_len[i] = 0.0, 0
                    tc = time.perf_counter()
                    o, _ = e.reset()
                    tm["env_reset"] += time.perf_counter() - tc
                    ep_route[i], ep_soc[i] = [e.node], [e.soc]
                obs_raw[i] = o
                tc = time.perf_counter()
                masks[i] = e.action_masks()
                tm["masks"] += time.perf_counter() - tc
            steps += n_envs
            tm["loop"] += time.perf_counter() - t1  # the whole env loop: step / reset / masks come off at the end
        if update:
            t0 = time.perf_counter()
            with torch.no_grad():
                next_value = policy.get_value(torch.from_numpy(normalise(obs_raw))).numpy()
            adv = np.zeros_like(b_rew)
            last = np.zeros(n_envs, np.float32)
            for t in reversed(range(n_steps)):
                if t == n_steps - 1:
                    nonterm, nv = 1.0 - next_done, next_value
                else:
                    nonterm, nv = 1.0 - b_done[t + 1], b_val[t + 1]
                delta = b_rew[t] + args.gamma * nv * nonterm - b_val[t]
                last = delta + args.gamma * args.gae_lambda * nonterm * last
                adv[t] = last
            ret = adv + b_val
            t1 = time.perf_counter()
            tm["gae"] += t1 - t0
            B = n_steps * n_envs
            t_obs = torch.from_numpy(b_obs.reshape(B, 26))
            t_mask = torch.from_numpy(b_mask.reshape(B, 9))
            t_act = torch.from_numpy(b_act.reshape(B))
            t_logp = torch.from_numpy(b_logp.reshape(B))
            t_adv = torch.from_numpy(adv.reshape(B))
            t_ret = torch.from_numpy(ret.reshape(B))
            mb = max(1, B // args.num_minibatches)
            for _epoch in range(args.update_epochs):
                perm = torch.randperm(B)
                approx_kl = 0.0
                for s in range(0, B, mb):
                    idx = perm[s:s + mb]
                    _, newlogp, entropy, newv = policy.get_action_and_value(t_obs[idx], t_mask[idx], t_act[idx])
                    logratio = newlogp - t_logp[idx]
                    ratio = logratio.exp()
                    with torch.no_grad():
                        approx_kl = float(((ratio - 1) - logratio).mean())
                    a_mb = t_adv[idx]
                    a_mb = (a_mb - a_mb.mean()) / (a_mb.std() + 1e-8)
                    pg = torch.max(-a_mb * ratio, -a_mb * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                    vl = 0.5 * ((newv - t_ret[idx]) ** 2).mean()
                    loss = pg - args.ent_coef * entropy.mean() + args.vf_coef * vl
                    optimizer.zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(policy.parameters(), args.max_grad_norm)
                    optimizer.step()
                if args.target_kl and approx_kl > args.target_kl:
                    break
            tm["update"] += time.perf_counter() - t1
        finished = finished[-400:]
        if not warm:
            batches += 1
        if t_begin is not None and time.perf_counter() - t_begin >= seconds:
            break
    wall = time.perf_counter() - t_begin
    cpu = time.process_time() - cpu_begin
    # "loop" so far holds the whole per-env loop: keep only what is not step / reset / masks
    tm["loop"] -= tm["env_step"] + tm["env_reset"] + tm["masks"]
    rollout = tm["policy"] + tm["env_step"] + tm["env_reset"] + tm["masks"] + tm["loop"]
    total = rollout + tm["gae"] + tm["update"]
    return {"envs": n_envs, "stage": stage, "wall_s": round(wall, 2), "steps": steps, "batches": batches,
            "episodes": episodes, "arrived": arrived, "steps_per_episode": round(steps / episodes, 1) if episodes else None,
            "rollout_steps_per_s": round(steps / rollout, 1), "steps_per_s": round(steps / total, 1),
            "cpu_s": round(cpu, 2), "steps_per_cpu_s": round(steps / cpu, 1),
            "seconds": {k: round(v, 3) for k, v in tm.items()},
            "share": {k: round(v / total, 4) for k, v in tm.items()},
            "us_per_step": {k: round(1e6 * v / steps, 1) for k, v in tm.items()}}


def markdown(res: dict) -> str:
    lines = [f"# PPO trainer throughput (before)\n\n{res['note']}\n\nmachine {res['machine']}, torch threads "
             f"{res['threads']}, policy {res['policy']}, region {res['region']}, action set {res['action_set']}, "
             f"num_steps {res['num_steps']} (x {res['batch_growth']} in the long stage), {res['seconds']} s per row\n",
             "| envs | stage | steps | episodes (arrived) | rollout steps/s | steps/s incl. update | steps / CPU s | "
             + " | ".join(f"{p} %" for p in PARTS) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(PARTS)]
    for r in res["rows"]:
        lines.append(f"| {r['envs']} | {r['stage']} | {r['steps']} | {r['episodes']} ({r['arrived']}) | "
                     f"{r['rollout_steps_per_s']:.0f} | {r['steps_per_s']:.0f} | {r['steps_per_cpu_s']:.0f} | "
                     + " | ".join(f"{100 * r['share'][p]:.1f}" for p in PARTS) + " |")
    lines.append("\nMicroseconds per env step:\n")
    lines.append("| envs | stage | " + " | ".join(PARTS) + " |")
    lines.append("|---|---|" + "---|" * len(PARTS))
    for r in res["rows"]:
        lines.append(f"| {r['envs']} | {r['stage']} | " + " | ".join(f"{r['us_per_step'][p]:.0f}" for p in PARTS) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", nargs="+", type=int, default=[1, 4, 16], help="numbers of envs (default 1 4 16)")
    ap.add_argument("--seconds", type=float, default=25.0, help="measured seconds per row (default 25)")
    ap.add_argument("--stages", nargs="+", type=int, default=[7], help="curriculum stages 1-7 (default 7: long)")
    ap.add_argument("--region", default="us")
    ap.add_argument("--config", default="default", help="training config of the Args (default: default)")
    ap.add_argument("--policy", default="shipped", help="'shipped' (assets/policy/vega_policy.pt), 'random' or a file")
    ap.add_argument("--no-update", action="store_true", help="rollouts only (no GAE / PPO update)")
    ap.add_argument("--out", help="output JSON (.md beside it); default: print only")
    a = ap.parse_args(argv)

    import torch

    from vega_core.rl import DEFAULT_POLICY
    from vega_core.rl.args import make_args
    from vega_core.rl.policy import MaskedPolicy

    args = make_args(a.config, region=a.region, out="/tmp/unused-bench-rl-throughput.pt")
    torch.set_num_threads(max(1, args.threads))
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    load_before = [round(x, 2) for x in os.getloadavg()]
    t0 = time.perf_counter()
    _, make_env, curriculum = build(args)
    build_s = time.perf_counter() - t0
    rows = []
    for stage in a.stages:
        for n in a.envs:
            if a.policy == "random":
                policy = MaskedPolicy(args.hidden)
            else:
                policy, _ = MaskedPolicy.load(DEFAULT_POLICY if a.policy == "shipped" else a.policy)
            optimizer = torch.optim.Adam(policy.parameters(), lr=args.learning_rate, eps=1e-5)
            r = measure(args, make_env, curriculum, policy, optimizer, n, stage, a.seconds, update=not a.no_update)
            rows.append(r)
            print(json.dumps({k: r[k] for k in ("envs", "stage", "steps", "episodes", "rollout_steps_per_s",
                                                "steps_per_s", "steps_per_cpu_s")}), json.dumps(r["share"]), flush=True)
    res = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "loadavg_before": load_before, "loadavg_after": [round(x, 2) for x in os.getloadavg()]},
           "note": "envs stepped one after the other in one Python process (ppo.py today); shares of the "
                   "measured wall time per part; steps / CPU s: the process's CPU time (robust to other load)",
           "threads": args.threads, "policy": a.policy, "region": a.region, "config": a.config,
           "action_set": args.action_set, "setting": args.setting, "num_steps": args.num_steps,
           "batch_growth": args.batch_growth,
           "update_epochs": args.update_epochs, "num_minibatches": args.num_minibatches, "seconds": a.seconds,
           "build_s": round(build_s, 1), "update": not a.no_update, "rows": rows}
    md = markdown(res)
    print(md)
    if a.out:
        out = Path(a.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=1))
        out.with_suffix(".md").write_text(md)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
