"""VEGA training in one readable file (CleanRL style): Phase A behaviour cloning, Phase B masked PPO + curriculum.

Run with ``vega train [--config default|quick|tiny] [--minutes N] [--rrd FILE] ...``. Every knob is a field of
:class:`Args`. Checkpoints (policy, optimiser, RNG states, counters) are written atomically every
``checkpoint_every`` updates and with ``--resume`` training continues from the last one (episodes in flight
restart). With ``minutes > 0`` training progress (curriculum stage, learning-rate annealing) is the larger of
``global_step / total_timesteps`` and ``elapsed / minutes``, so a time-boxed run still walks the whole
curriculum; without it a run is deterministic for a seed (single thread).

A training checkpoint ``C`` (``--checkpoint``) is weights-only like a policy (:mod:`vega_core.rl.policy`):
``C`` holds tensors only (``{"policy": state_dict, "optimizer": state_dict, "torch_rng": uint8 tensor}``,
read with ``torch.load(..., weights_only=True)``) and ``C.json`` (``C`` + ``.json``) the rest: counters,
elapsed PPO time, the environments' numpy RNG states, the summary so far (history included), the hidden
width and the sha256 of ``C``. A file that is not such a pair is refused with a ``ValueError``.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torch import nn

from vega_core.paths import cache_dir
from vega_core.rl.args import CONFIGS, Args, make_args  # noqa: F401 (the training configuration; re-exported)
from vega_core.rl.env import env_kwargs


def _save_atomic(tensors: dict, state: dict, path: Path) -> None:
    """Write the checkpoint ``path`` (tensors only) and ``path.json`` (everything else), each atomically."""
    from vega_core.rl.policy import CKPT_FORMAT, _sha256, write_json_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(tensors, tmp)
    write_json_atomic(ckpt_meta_path(path), {"format": CKPT_FORMAT, "version": 2, **state,
                                              "weights_sha256": _sha256(tmp)})
    os.replace(tmp, path)


def ckpt_meta_path(path: str | Path) -> Path:
    """The JSON beside a training checkpoint (``C`` -> ``C.json``)."""
    return Path(path).with_name(Path(path).name + ".json")


def load_checkpoint(path: str | Path) -> tuple[dict, dict]:
    """``(tensors, state)`` of a training checkpoint written by :func:`train` (weights-only, see above).

    Raises
    ------
    ValueError
        when ``path`` is not a VEGA training checkpoint (pickle with Python objects, random bytes, JSON, a
        directory, missing or mismatching ``.json``).
    """
    from vega_core.rl.policy import CKPT_FORMAT, load_weights, read_json_sidecar

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"checkpoint {path} is a directory: give a checkpoint file written by 'vega train'")
    ck = load_weights(path, "checkpoint")
    if not isinstance(ck, dict) or not isinstance(ck.get("policy"), dict) or \
            not isinstance(ck.get("optimizer"), dict) or not isinstance(ck.get("torch_rng"), torch.Tensor):
        raise ValueError(f"checkpoint {path} is not a VEGA training checkpoint (expected policy, optimizer and "
                         f"RNG state); give a file written by 'vega train --checkpoint'")
    tensors = {k: ck[k] for k in ("policy", "optimizer", "torch_rng")}
    if "global_step" in ck:  # single file of earlier versions (plain values, read weights-only as well)
        state = {k: ck[k] for k in ck if k not in tensors}
    else:
        state = read_json_sidecar(ckpt_meta_path(path), path, "checkpoint")
        if state.get("format") != CKPT_FORMAT:
            raise ValueError(f"{ckpt_meta_path(path)} is not VEGA training-checkpoint metadata "
                             f"(format {state.get('format')!r})")
    missing = [k for k in ("global_step", "update", "ppo_elapsed", "env_rng") if k not in state]
    if missing:
        raise ValueError(f"checkpoint {path} lacks {', '.join(missing)}; give a file written by 'vega train'")
    return tensors, state


class _Recorder:
    """Optional rerun logging of curves and rollouts."""

    def __init__(self, path: str) -> None:
        self.rr = None
        if path:
            import rerun as rr

            rr.init("vega_train", spawn=False)
            rr.save(path)
            self.rr = rr

    def scalars(self, update: int, values: dict[str, float]) -> None:
        if self.rr is None:
            return
        self.rr.set_time("update", sequence=update)
        for k, v in values.items():
            if v is not None and np.isfinite(v):
                self.rr.log(f"train/{k}", self.rr.Scalars(float(v)))

    def rollout(self, update: int, tables, nodes: list[int], socs: list[float]) -> None:
        if self.rr is None or len(nodes) < 2:
            return
        rr = self.rr
        rr.set_time("update", sequence=update)
        pts = np.stack([tables.lon_deg[nodes], tables.lat_deg[nodes]], axis=1)
        rr.log("rollout/route", rr.LineStrips2D([pts]))
        rr.log("rollout/soc_pct", rr.SeriesLines(names="SoC %"), static=True)
        for i, s in enumerate(socs):
            rr.set_time("rollout_step", sequence=i)
            rr.log("rollout/soc_pct", rr.Scalars(float(s)))
        rr.reset_time()


def train(args: Args, graph=None) -> dict:
    """Run Phase A (BC) and Phase B (PPO) and write the policy to ``args.out``; returns a summary dict."""
    from vega_core.energy.physics import load_vehicle
    from vega_core.planners.trip import PlanOptions
    from vega_core.rl.bc import collect_teacher_data, train_bc
    from vega_core.rl.curriculum import Curriculum, PairSampler
    from vega_core.rl.env import EVRoutingEnv
    from vega_core.rl.features import GraphTables, normalise
    from vega_core.rl.policy import MaskedPolicy
    from vega_core.rl.reward import RewardConfig

    t_start = time.time()
    torch.set_num_threads(max(1, args.threads))
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    if args.setting not in ("paper", "default"):
        raise ValueError(f"setting must be 'paper' or 'default', got {args.setting!r}")
    # the shipped policy was trained in the paper's setting (reserve 0, no overhead, one curve, 2022 chargers)
    options = PlanOptions.paper(initial_soc_pct=args.initial_soc_pct) if args.setting == "paper" \
        else PlanOptions(initial_soc_pct=args.initial_soc_pct)
    if graph is None:
        from vega_core.graph import load_region

        graph = load_region(args.region, chargers=options.chargers)
    # the policy's MDP has chargers on road nodes (the paper's): train on the folded view, as it is deployed
    # (vega_core.rl.stations_view; the deployed roll-out adds the access legs back)
    from vega_core.planners.simulate import charging_table
    from vega_core.rl.policy_planner import folded_view

    vehicle = load_vehicle(args.vehicle)
    graph = folded_view(graph, vehicle, options).graph
    site_charging = charging_table(graph, vehicle, options)
    tables = GraphTables.build(graph, vehicle)
    reward = RewardConfig.preset(args.reward)
    ekw = env_kwargs(args.action_set)
    soc_range = (min(args.start_soc_min_pct, args.initial_soc_pct), args.initial_soc_pct)
    curriculum = Curriculum(long_max_km=args.long_max_km)
    pairs = PairSampler(tables)
    ckpt_path = Path(args.checkpoint) if args.checkpoint else \
        cache_dir() / "rl" / f"{args.config}-seed{args.seed}.ckpt"

    if ckpt_path.is_dir():
        raise ValueError(f"checkpoint {ckpt_path} is a directory: give a file path for --checkpoint")
    policy = MaskedPolicy(args.hidden)
    optimizer = torch.optim.Adam(policy.parameters(), lr=args.learning_rate, eps=1e-5)
    rec = _Recorder(args.rrd)
    summary: dict = {"args": asdict(args), "region": graph.region, "graph_nodes": graph.n_nodes}
    global_step, update, ppo_elapsed = 0, 0, 0.0
    env_rng_states = None
    if args.resume and ckpt_path.is_file():
        tensors, ck = load_checkpoint(ckpt_path)
        try:
            policy.load_state_dict(tensors["policy"])
            optimizer.load_state_dict(tensors["optimizer"])
            torch.set_rng_state(tensors["torch_rng"])
        except (RuntimeError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"checkpoint {ckpt_path} does not fit this run (hidden={args.hidden}): "
                             f"{str(exc).splitlines()[0][:200]}") from None
        global_step, update, ppo_elapsed = int(ck["global_step"]), int(ck["update"]), float(ck["ppo_elapsed"])
        env_rng_states = ck["env_rng"]
        summary.update(ck.get("summary", {}))
        summary["resumed_from_update"] = update
    else:
        # ---------------------------------------------------------------- Phase A: behaviour cloning
        rng = np.random.default_rng(args.seed)
        bc_stages = [d for d in curriculum.stages_km if d <= args.bc_max_km] or [curriculum.stages_km[0]]
        long_bc = args.bc_max_km > curriculum.stages_km[-1]
        bc_pairs = []
        for i in range(args.bc_pairs):
            d = bc_stages[i % len(bc_stages)]
            if long_bc and i % 3 == 2:  # a third of the routes are long: charging decisions at passing chargers
                d = float(rng.uniform(curriculum.stages_km[-1], args.bc_max_km))
            try:
                bc_pairs.append(pairs.sample(rng, d, curriculum.tol))
            except ValueError:
                continue
        t0 = time.time()
        socs = rng.uniform(*soc_range, size=len(bc_pairs))
        data = collect_teacher_data(graph, tables, bc_pairs, options, vehicle, socs=socs, teacher=args.teacher,
                                    reward=reward, nmax_factor=args.nmax_factor, progress=args.progress,
                                    env_kwargs=ekw)
        summary["teacher"] = data.stats
        summary["teacher_s"] = time.time() - t0
        if data.actions.size:
            summary["bc"] = train_bc(policy, data, epochs=args.bc_epochs, lr=args.bc_lr, seed=args.seed)

    # -------------------------------------------------------------------- Phase B: PPO with curriculum
    envs = [EVRoutingEnv(tables, reward=reward, options=options, sampler=curriculum.make_sampler(pairs),
                         nmax_factor=args.nmax_factor, start_soc_range=soc_range, site_charging=site_charging, **ekw)
            for _ in range(args.num_envs)]
    obs_raw, masks = [], []
    for i, e in enumerate(envs):
        o, _ = e.reset(seed=args.seed * 1000 + i)
        if env_rng_states is not None:
            e.np_random.bit_generator.state = env_rng_states[i]
            o, _ = e.reset()
        obs_raw.append(o)
        masks.append(e.action_masks())
    obs_raw, masks = np.asarray(obs_raw), np.asarray(masks)
    ep_ret = np.zeros(args.num_envs)
    ep_len = np.zeros(args.num_envs, dtype=np.int64)
    ep_route: list[list[int]] = [[e.node] for e in envs]
    ep_soc: list[list[float]] = [[e.soc] for e in envs]
    finished: list[dict] = []
    history: list[dict] = summary.get("history", [])

    def progress_now() -> float:
        p = global_step / max(1, args.total_timesteps)
        if args.minutes > 0:
            p = max(p, (ppo_elapsed + time.time() - t_phase) / (60.0 * args.minutes))
        return min(1.0, p)

    t_phase = time.time()
    bar = None
    if args.progress:
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        bar = Progress(TextColumn("PPO"), BarColumn(), TextColumn("{task.percentage:>5.1f}% {task.fields[info]}"),
                       TimeElapsedColumn())
        task = bar.add_task("ppo", total=1.0, info="")
        bar.start()
    try:
        while progress_now() < 1.0:
            prog = progress_now()
            stage = curriculum.stage_at(prog)
            curriculum.stage = stage
            n_steps = args.num_steps * (args.batch_growth if stage == curriculum.n_stages else 1)
            if args.anneal_lr:
                optimizer.param_groups[0]["lr"] = args.learning_rate * max(0.02, 1.0 - prog)
            b_obs = np.zeros((n_steps, args.num_envs, 26), np.float32)
            b_mask = np.zeros((n_steps, args.num_envs, 9), bool)
            b_act = np.zeros((n_steps, args.num_envs), np.int64)
            b_logp = np.zeros((n_steps, args.num_envs), np.float32)
            b_rew = np.zeros((n_steps, args.num_envs), np.float32)
            b_done = np.zeros((n_steps, args.num_envs), np.float32)
            b_val = np.zeros((n_steps, args.num_envs), np.float32)
            next_done = np.zeros(args.num_envs, np.float32)
            for step in range(n_steps):
                x = normalise(obs_raw)
                b_obs[step], b_mask[step], b_done[step] = x, masks, next_done
                with torch.no_grad():
                    a, logp, _, v = policy.get_action_and_value(torch.from_numpy(x), torch.from_numpy(masks))
                a = a.numpy()
                b_act[step], b_logp[step], b_val[step] = a, logp.numpy(), v.numpy()
                for i, e in enumerate(envs):
                    o, r, term, trunc, info = e.step(int(a[i]))
                    ep_ret[i] += r
                    ep_len[i] += 1
                    b_rew[step, i] = r * args.reward_scale
                    if len(ep_route[i]) < 20000:
                        ep_route[i].append(e.node)
                        ep_soc[i].append(e.soc)
                    done = term or trunc
                    next_done[i] = float(done)
                    if done:
                        finished.append({"return": ep_ret[i], "length": int(ep_len[i]), "success": info["arrived"],
                                         "depleted": info["depleted"], "stage": e.stage, "d0": e.d0,
                                         "route": ep_route[i], "soc": ep_soc[i]})
                        ep_ret[i], ep_len[i] = 0.0, 0
                        o, _ = e.reset()
                        ep_route[i], ep_soc[i] = [e.node], [e.soc]
                    obs_raw[i] = o
                    masks[i] = e.action_masks()
                global_step += args.num_envs
            # GAE
            with torch.no_grad():
                next_value = policy.get_value(torch.from_numpy(normalise(obs_raw))).numpy()
            adv = np.zeros_like(b_rew)
            last = np.zeros(args.num_envs, np.float32)
            for t in reversed(range(n_steps)):
                if t == n_steps - 1:
                    nonterm, nv = 1.0 - next_done, next_value
                else:
                    nonterm, nv = 1.0 - b_done[t + 1], b_val[t + 1]
                delta = b_rew[t] + args.gamma * nv * nonterm - b_val[t]
                last = delta + args.gamma * args.gae_lambda * nonterm * last
                adv[t] = last
            ret = adv + b_val
            # PPO update
            B = n_steps * args.num_envs
            t_obs = torch.from_numpy(b_obs.reshape(B, 26))
            t_mask = torch.from_numpy(b_mask.reshape(B, 9))
            t_act = torch.from_numpy(b_act.reshape(B))
            t_logp = torch.from_numpy(b_logp.reshape(B))
            t_adv = torch.from_numpy(adv.reshape(B))
            t_ret = torch.from_numpy(ret.reshape(B))
            mb = max(1, B // args.num_minibatches)
            clipfracs, approx_kl, ent_v, pg_v, v_v = [], 0.0, 0.0, 0.0, 0.0
            for _epoch in range(args.update_epochs):
                perm = torch.randperm(B)
                for s in range(0, B, mb):
                    idx = perm[s:s + mb]
                    _, newlogp, entropy, newv = policy.get_action_and_value(t_obs[idx], t_mask[idx], t_act[idx])
                    logratio = newlogp - t_logp[idx]
                    ratio = logratio.exp()
                    with torch.no_grad():
                        approx_kl = float(((ratio - 1) - logratio).mean())
                        clipfracs.append(float(((ratio - 1.0).abs() > args.clip_coef).float().mean()))
                    a_mb = t_adv[idx]
                    a_mb = (a_mb - a_mb.mean()) / (a_mb.std() + 1e-8)
                    pg = torch.max(-a_mb * ratio, -a_mb * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                    vl = 0.5 * ((newv - t_ret[idx]) ** 2).mean()
                    ent = entropy.mean()
                    loss = pg - args.ent_coef * ent + args.vf_coef * vl
                    optimizer.zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(policy.parameters(), args.max_grad_norm)
                    optimizer.step()
                    ent_v, pg_v, v_v = float(ent.detach()), float(pg.detach()), float(vl.detach())
                if args.target_kl and approx_kl > args.target_kl:
                    break
            update += 1
            recent = finished[-200:]
            row = {"update": update, "global_step": global_step, "stage": stage,
                   "episodes": len(finished), "approx_kl": approx_kl, "entropy": ent_v, "pg_loss": pg_v,
                   "value_loss": v_v, "clipfrac": float(np.mean(clipfracs)) if clipfracs else 0.0,
                   "lr": optimizer.param_groups[0]["lr"]}
            if recent:
                row.update(return_mean=float(np.mean([f["return"] for f in recent])),
                           success_rate=float(np.mean([f["success"] for f in recent])),
                           depletion_rate=float(np.mean([f["depleted"] for f in recent])),
                           episode_length=float(np.mean([f["length"] for f in recent])))
            history.append(row)
            rec.scalars(update, {k: row.get(k) for k in ("return_mean", "success_rate", "episode_length",
                                                        "approx_kl", "entropy", "stage", "depletion_rate")})
            if finished and update % 5 == 1:  # sample rollout: updates 1, 6, 11, ...
                f = finished[-1]
                rec.rollout(update, tables, f["route"], f["soc"])
            finished = finished[-400:]
            for f in finished[:-1]:
                f["route"] = f["soc"] = []  # keep memory flat; only the latest rollout is logged
            if bar is not None:
                bar.update(task, completed=progress_now(), info=f"stage {stage} upd {update} "
                           f"succ {row.get('success_rate', 0):.2f} ret {row.get('return_mean', 0):.0f}")
            if update % args.checkpoint_every == 0:
                summary["history"] = history
                _save_atomic({"policy": policy.state_dict(), "optimizer": optimizer.state_dict(),
                              "torch_rng": torch.get_rng_state()},
                             {"global_step": global_step, "update": update,
                              "ppo_elapsed": ppo_elapsed + time.time() - t_phase,
                              "env_rng": [e.np_random.bit_generator.state for e in envs],
                              "summary": summary, "hidden": args.hidden}, ckpt_path)
    finally:
        if bar is not None:
            bar.stop()
    summary["history"] = history
    summary.update(global_step=global_step, updates=update, wall_s=time.time() - t_start,
                   ppo_s=ppo_elapsed + time.time() - t_phase)
    meta = {k: v for k, v in summary.items() if k != "history"}
    meta["final"] = history[-1] if history else {}
    policy.save(args.out, meta=meta)
    hist_path = Path(args.out).with_suffix(".history.json")
    hist_path.write_text(json.dumps({"meta": meta, "history": history}, indent=1, default=str))
    summary["out"] = str(args.out)
    return summary
