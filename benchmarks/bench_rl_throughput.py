"""Environment throughput of the PPO trainer (``vega_core/rl/ppo.py::train``): env steps/s per number of envs and
worker processes.

Issue 15's "before / after" of faster training. Each row runs Phase B of :func:`vega_core.rl.ppo.train` with the
trainer's own pieces: :class:`~vega_core.rl.ppo.TrainingSetup` (the folded graph, environments, reward, curriculum
sampler, start-SoC range and, for ``--config realistic``, the randomised cars), :class:`~vega_core.rl.vector.VecEnv`
(``--workers 0``: the environments stepped one after the other in this process, as before issue 15; ``k``: split
over ``k`` forked processes), :func:`~vega_core.rl.ppo.collect_rollout`, :func:`~vega_core.rl.ppo.gae` and
:func:`~vega_core.rl.ppo.ppo_update`, with timers around each part:

- ``policy``: ``normalise`` + torch forward + sampling (per rollout step, all envs at once);
- ``env``: the vector step as the trainer waits for it (with workers: the slowest worker's group);
- ``gae`` and ``update``: per batch.

``env_step_s`` / ``env_reset_s`` are the seconds inside ``EVRoutingEnv.step`` / ``reset``, summed over the
environments (with workers they overlap in wall time). Steps are environment transitions (a drive-to-charger macro
is one step). ``rollout_steps_per_s`` counts the rollout only; ``steps_per_s`` includes GAE and the update (what
training sees). The acting policy is the shipped one of the config's observation width by default (``--policy random`` for a fresh network) and
the curriculum stage is fixed per row (``--stages``; 7 = the long 300-3000 km stage where training spends most of
its steps).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_rl_throughput.py [--envs 1 4 16] [--workers 0 2] \
        [--seconds 25] [--stages 7] [--region us] [--config default] [--out benchmarks/results/rl_throughput.json]

Prints the table; writes JSON (and ``.md`` beside it) only to ``--out``. The tracked ``rl_throughput`` is a side by
side of two code versions; the older "before" file (``rl_throughput_before``, in git at e97417f) was written by the
previous version of this script, which re-typed the trainer's loop.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PARTS = ("policy", "env", "gae", "update")


def measure(setup, policy, optimizer, n_envs: int, workers: int, stage: int, seconds: float,
            warmup_batches: int = 1, update: bool = True) -> dict:
    """Train with ``n_envs`` envs on ``workers`` processes at curriculum ``stage`` for about ``seconds``."""
    import torch

    from vega_core.rl.features import normalise
    from vega_core.rl.ppo import collect_rollout, gae, ppo_update
    from vega_core.rl.vector import VecEnv

    args = setup.args
    setup.curriculum.stage = stage
    n_steps = args.num_steps * (args.batch_growth if stage == setup.curriculum.n_stages else 1)  # as ppo.py
    with VecEnv(setup.make_env, n_envs, workers) as vec:
        obs, masks = vec.reset([args.seed * 1000 + i for i in range(n_envs)])
        batches = steps = episodes = arrived = 0
        tm: dict = {}
        t_begin = cpu_begin = None
        env0: dict = {}
        while True:
            if batches == warmup_batches:  # numba kernels loaded, first resets done
                tm = dict.fromkeys(PARTS, 0.0)
                steps = episodes = arrived = 0
                env0 = vec.timing()
                t_begin, cpu_begin = time.perf_counter(), time.process_time()
            batch, obs, masks, ended = collect_rollout(vec, policy, obs, masks, n_steps, stage, args.reward_scale,
                                                       timers=tm)
            steps += n_steps * n_envs
            episodes += len(ended)
            arrived += sum(bool(f["success"]) for f in ended)
            if update:
                t0 = time.perf_counter()
                with torch.no_grad():
                    next_value = policy.get_value(torch.from_numpy(normalise(obs))).numpy()
                adv, ret = gae(batch, next_value, args.gamma, args.gae_lambda)
                t1 = time.perf_counter()
                ppo_update(policy, optimizer, batch, adv, ret, args)
                tm["gae"] = tm.get("gae", 0.0) + t1 - t0
                tm["update"] = tm.get("update", 0.0) + time.perf_counter() - t1
            batches += 1
            if t_begin is not None and time.perf_counter() - t_begin >= seconds:
                break
        env1 = vec.timing()
    wall = time.perf_counter() - t_begin
    cpu = time.process_time() - cpu_begin
    tm = {k: tm.get(k, 0.0) for k in PARTS}
    rollout = tm["policy"] + tm["env"]
    total = rollout + tm["gae"] + tm["update"]
    inside = {k: round(env1[k] - env0.get(k, 0), 3) for k in ("step_s", "reset_s", "steps", "resets")}
    return {"envs": n_envs, "workers": workers, "stage": stage, "wall_s": round(wall, 2), "steps": steps,
            "batches": batches - warmup_batches, "episodes": episodes, "arrived": arrived,
            "steps_per_episode": round(steps / episodes, 1) if episodes else None,
            "rollout_steps_per_s": round(steps / rollout, 1), "steps_per_s": round(steps / total, 1),
            "trainer_cpu_s": round(cpu, 2), "seconds": {k: round(v, 3) for k, v in tm.items()},
            "share": {k: round(v / total, 4) for k, v in tm.items()},
            "us_per_step": {k: round(1e6 * v / steps, 1) for k, v in tm.items()},
            "env_inside": inside,
            "reset_ms": round(1e3 * inside["reset_s"] / inside["resets"], 2) if inside["resets"] else None,
            "step_us": round(1e6 * inside["step_s"] / inside["steps"], 1) if inside["steps"] else None}


def markdown(res: dict) -> str:
    lines = [f"# PPO trainer throughput\n\n{res['note']}\n\nmachine {res['machine']}, torch threads "
             f"{res['threads']}, policy {res['policy']}, region {res['region']}, config {res['config']} (action set "
             f"{res['action_set']}, observation {res['observation']}, setting {res['setting']}, vehicles "
             f"{res['vehicles'] or 'one'}), num_steps {res['num_steps']} (x {res['batch_growth']} in the long "
             f"stage), {res['seconds']} s per row\n",
             "| envs | workers | stage | steps | episodes (arrived) | rollout steps/s | steps/s incl. update | "
             "reset ms | step us | " + " | ".join(f"{p} %" for p in PARTS) + " |",
             "|---|---|---|---|---|---|---|---|---|" + "---|" * len(PARTS)]
    for r in res["rows"]:
        lines.append(f"| {r['envs']} | {r['workers']} | {r['stage']} | {r['steps']} | {r['episodes']} ({r['arrived']}) | "
                     f"{r['rollout_steps_per_s']:.0f} | {r['steps_per_s']:.0f} | {r['reset_ms']} | {r['step_us']} | "
                     + " | ".join(f"{100 * r['share'][p]:.1f}" for p in PARTS) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", nargs="+", type=int, default=[1, 4, 16], help="numbers of envs (default 1 4 16)")
    ap.add_argument("--workers", nargs="+", type=int, default=[0, 2],
                    help="worker processes per row (default 0 2; rows with more workers than envs are skipped)")
    ap.add_argument("--seconds", type=float, default=25.0, help="measured seconds per row (default 25)")
    ap.add_argument("--stages", nargs="+", type=int, default=[7], help="curriculum stages 1-7 (default 7: long)")
    ap.add_argument("--region", default="us")
    ap.add_argument("--config", default="default", help="training config of the Args (default: default)")
    ap.add_argument("--policy", default="shipped",
                    help="'shipped' (of the config's observation: assets/policy/vega_policy.pt for 'vehicle', "
                         "vega_policy_table2.pt for 'table2'), 'random' or a file")
    ap.add_argument("--no-update", action="store_true", help="rollouts only (no GAE / PPO update)")
    ap.add_argument("--out", help="output JSON (.md beside it); default: print only")
    a = ap.parse_args(argv)

    from dataclasses import replace

    import torch

    from vega_core.rl.args import make_args
    from vega_core.rl.policy import MaskedPolicy
    from vega_core.rl.ppo import TrainingSetup, warm_start

    args = make_args(a.config, region=a.region, out="/tmp/unused-bench-rl-throughput.pt", progress=False)
    torch.set_num_threads(max(1, args.threads))
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    load_before = [round(x, 2) for x in os.getloadavg()]
    t0 = time.perf_counter()
    setup = TrainingSetup.build(args)
    build_s = time.perf_counter() - t0
    rows = []
    for stage in a.stages:
        for w in a.workers:
            for n in a.envs:
                if w > n:
                    continue
                if a.policy == "random":
                    policy = MaskedPolicy(args.hidden, setup.dim)
                elif a.policy == "shipped":  # the shipped policy of the config's observation width
                    policy = warm_start(replace(args, init_policy="shipped" if setup.dim == 32 else "table2"),
                                        setup.dim)
                else:
                    policy, _ = MaskedPolicy.load(a.policy)
                optimizer = torch.optim.Adam(policy.parameters(), lr=args.learning_rate, eps=1e-5)
                r = measure(setup, policy, optimizer, n, w, stage, a.seconds, update=not a.no_update)
                rows.append(r)
                print(json.dumps({k: r[k] for k in ("envs", "workers", "stage", "steps", "episodes",
                                                    "rollout_steps_per_s", "steps_per_s", "reset_ms", "step_us")}),
                      json.dumps(r["share"]), flush=True)
    res = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "loadavg_before": load_before, "loadavg_after": [round(x, 2) for x in os.getloadavg()]},
           "note": "the trainer's own rollout / GAE / update (vega_core.rl.ppo) over VecEnv; shares of the measured "
                   "wall time per part; reset ms / step us: inside EVRoutingEnv, per call",
           "threads": args.threads, "policy": a.policy, "region": a.region, "config": a.config,
           "action_set": args.action_set, "observation": args.observation, "vehicles": args.vehicles,
           "setting": args.setting, "num_steps": args.num_steps, "batch_growth": args.batch_growth,
           "update_epochs": args.update_epochs, "num_minibatches": args.num_minibatches, "seconds": a.seconds,
           "build_s": round(build_s, 1), "update": not a.no_update, "rows": rows}
    md = markdown(res)
    print(md)
    if a.out:
        from _results import write_json_md

        write_json_md(Path(a.out), res, md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
