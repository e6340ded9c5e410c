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
from dataclasses import asdict, dataclass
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


@dataclass
class TrainingSetup:
    """Everything Phase A and B train on, built once from :class:`Args` (:meth:`build`); also what
    ``benchmarks/bench_rl_throughput.py`` measures. ``graph`` is the folded view (chargers on road nodes, as the
    policy is deployed: :mod:`vega_core.rl.stations_view`)."""

    args: Args
    graph: object
    vehicle: object
    options: object
    tables: object
    site_charging: object
    reward: object
    dim: int
    env_kwargs: dict
    conditions: object
    soc_range: tuple[float, float]
    curriculum: object
    pairs: object
    sampler: object
    """the curriculum sampler every environment shares (:meth:`Curriculum.make_sampler`)"""

    @classmethod
    def build(cls, args: Args, graph=None) -> TrainingSetup:
        from vega_core.planners.simulate import charging_table
        from vega_core.planners.trip import PlanOptions
        from vega_core.rl.curriculum import Curriculum, PairSampler
        from vega_core.rl.features import GraphTables, obs_dim, vehicle_features
        from vega_core.rl.policy_planner import folded_view
        from vega_core.rl.reward import RewardConfig
        from vega_core.vehicles.load import load_vehicle

        if args.setting not in ("paper", "default"):
            raise ValueError(f"setting must be 'paper' or 'default', got {args.setting!r}")
        # 'paper': reserve 0, no overhead, one curve, the 2022 chargers (the Table II policy); 'default': PlanOptions()
        options = PlanOptions.paper(initial_soc_pct=args.initial_soc_pct) if args.setting == "paper" \
            else PlanOptions(initial_soc_pct=args.initial_soc_pct)
        if graph is None:
            from vega_core.graph import load_region

            graph = load_region(args.region, chargers=options.chargers)
        vehicle = load_vehicle(args.vehicle)
        graph = folded_view(graph, vehicle, options).graph
        tables = GraphTables.build(graph, vehicle)
        ekw = {**env_kwargs(args.action_set), "observation": args.observation,
               "vehicle_obs": vehicle_features(vehicle) if args.observation == "vehicle" else None}
        curriculum = Curriculum(long_max_km=args.long_max_km)
        pairs = PairSampler(tables)
        return cls(args, graph, vehicle, options, tables, charging_table(graph, vehicle, options),
                   RewardConfig.preset(args.reward), obs_dim(args.observation), ekw,
                   training_conditions(args, graph, options, tables),
                   (min(args.start_soc_min_pct, args.initial_soc_pct), args.initial_soc_pct), curriculum, pairs,
                   curriculum.make_sampler(pairs))

    def make_env(self, i: int = 0):
        """Phase B environment ``i`` (all share the curriculum sampler; seeds are given at reset)."""
        from vega_core.rl.env import EVRoutingEnv

        a = self.args
        return EVRoutingEnv(self.tables, reward=self.reward, options=self.options, sampler=self.sampler,
                            nmax_factor=a.nmax_factor, start_soc_range=self.soc_range, site_charging=self.site_charging,
                            conditions=self.conditions, **self.env_kwargs)


def train(args: Args, graph=None) -> dict:
    """Run Phase A (BC) and Phase B (PPO) and write the policy to ``args.out``; returns a summary dict."""
    from vega_core.rl.bc import collect_teacher_data, train_bc
    from vega_core.rl.features import normalise
    from vega_core.rl.policy import MaskedPolicy
    from vega_core.rl.vector import VecEnv

    t_start = time.time()
    torch.set_num_threads(max(1, args.threads))
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    setup = TrainingSetup.build(args, graph)
    graph, vehicle, options, tables, reward = setup.graph, setup.vehicle, setup.options, setup.tables, setup.reward
    dim, ekw, conditions, soc_range = setup.dim, setup.env_kwargs, setup.conditions, setup.soc_range
    curriculum, pairs = setup.curriculum, setup.pairs
    ckpt_path = Path(args.checkpoint) if args.checkpoint else \
        cache_dir() / "rl" / f"{args.config}-seed{args.seed}.ckpt"

    if ckpt_path.is_dir():
        raise ValueError(f"checkpoint {ckpt_path} is a directory: give a file path for --checkpoint")
    policy = MaskedPolicy(args.hidden, dim)
    if args.init_policy:
        policy = warm_start(args, dim)
    optimizer = torch.optim.Adam(policy.parameters(), lr=args.learning_rate, eps=1e-5)
    rec = _Recorder(args.rrd)
    summary: dict = {"args": asdict(args), "region": graph.region, "graph_nodes": graph.n_nodes}
    if conditions is not None:
        summary["vehicles"] = [c.name for c in conditions.contexts]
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
    elif args.init_policy:
        summary["init_policy"] = str(args.init_policy)  # warm start: no behaviour cloning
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
    vec = VecEnv(setup.make_env, args.num_envs, args.workers)
    obs_raw, masks = vec.reset([args.seed * 1000 + i for i in range(args.num_envs)])
    if env_rng_states is not None:
        obs_raw, masks = vec.set_rng_states(env_rng_states)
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
            batch, obs_raw, masks, ended = collect_rollout(vec, policy, obs_raw, masks, n_steps, stage,
                                                           args.reward_scale)
            finished.extend(ended)
            global_step += n_steps * args.num_envs
            with torch.no_grad():
                next_value = policy.get_value(torch.from_numpy(normalise(obs_raw))).numpy()
            adv, ret = gae(batch, next_value, args.gamma, args.gae_lambda)
            stats = ppo_update(policy, optimizer, batch, adv, ret, args)
            update += 1
            recent = finished[-200:]
            row = {"update": update, "global_step": global_step, "stage": stage,
                   "episodes": len(finished), **stats, "lr": optimizer.param_groups[0]["lr"]}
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
                              "env_rng": vec.rng_states(),
                              "summary": summary, "hidden": args.hidden}, ckpt_path)
    finally:
        vec.close()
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


def collect_rollout(vec, policy, obs_raw: np.ndarray, masks: np.ndarray, n_steps: int, stage: int,
                    reward_scale: float, timers: dict | None = None):
    """``n_steps`` lock-step transitions of every environment of ``vec`` (:class:`~vega_core.rl.vector.VecEnv`)
    with actions sampled from ``policy``.

    Returns ``(batch, obs_raw, masks, finished)``: ``batch`` holds ``obs`` (T, N, D) float32 normalised,
    ``mask`` (T, N, 9), ``act`` / ``logp`` / ``val`` / ``rew`` (scaled by ``reward_scale``) / ``done`` (T, N)
    (``done[t]``: the observation ``t`` starts a new episode) and ``next_done`` (N,); then the observations
    and masks to continue from and the episodes that ended. ``timers`` (optional) accumulates the seconds of
    ``"policy"`` (normalise + forward + sampling) and ``"env"`` (the vector step, workers included)."""
    from vega_core.rl.features import normalise

    n = obs_raw.shape[0]
    b = {"obs": np.zeros((n_steps, n, obs_raw.shape[1]), np.float32), "mask": np.zeros((n_steps, n, 9), bool),
         "act": np.zeros((n_steps, n), np.int64), "logp": np.zeros((n_steps, n), np.float32),
         "rew": np.zeros((n_steps, n), np.float32), "done": np.zeros((n_steps, n), np.float32),
         "val": np.zeros((n_steps, n), np.float32)}
    next_done = np.zeros(n, np.float32)
    finished: list[dict] = []
    clock = time.perf_counter
    for step in range(n_steps):
        t0 = clock()
        x = normalise(obs_raw)
        b["obs"][step], b["mask"][step], b["done"][step] = x, masks, next_done
        with torch.no_grad():
            a, logp, _, v = policy.get_action_and_value(torch.from_numpy(x), torch.from_numpy(masks))
        a = a.numpy()
        b["act"][step], b["logp"][step], b["val"][step] = a, logp.numpy(), v.numpy()
        t1 = clock()
        obs_raw, masks, r, done, ended = vec.step(a, stage)
        if timers is not None:
            timers["policy"] = timers.get("policy", 0.0) + t1 - t0
            timers["env"] = timers.get("env", 0.0) + clock() - t1
        b["rew"][step] = r * reward_scale
        next_done = done.astype(np.float32)
        finished.extend(ended)
    b["next_done"] = next_done
    return b, obs_raw, masks, finished


def gae(batch: dict, next_value: np.ndarray, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates and returns ``(adv, ret)``, both (T, N), of a :func:`collect_rollout`
    batch; ``next_value`` (N,) is the critic's value of the observations after the last step."""
    rew, val, done = batch["rew"], batch["val"], batch["done"]
    n_steps = rew.shape[0]
    adv = np.zeros_like(rew)
    last = np.zeros(rew.shape[1], np.float32)
    for t in reversed(range(n_steps)):
        if t == n_steps - 1:
            nonterm, nv = 1.0 - batch["next_done"], next_value
        else:
            nonterm, nv = 1.0 - done[t + 1], val[t + 1]
        delta = rew[t] + gamma * nv * nonterm - val[t]
        last = delta + gamma * lam * nonterm * last
        adv[t] = last
    return adv, adv + val


def ppo_update(policy, optimizer, batch: dict, adv: np.ndarray, ret: np.ndarray, args: Args) -> dict:
    """The clipped PPO update (``update_epochs`` x ``num_minibatches``, advantage normalisation per minibatch,
    gradient clipping, early stop above ``target_kl``) on one batch; returns the last values of ``approx_kl``,
    ``entropy``, ``pg_loss``, ``value_loss`` and the mean ``clipfrac``."""
    T, N = batch["act"].shape
    B = T * N
    t_obs = torch.from_numpy(batch["obs"].reshape(B, -1))
    t_mask = torch.from_numpy(batch["mask"].reshape(B, 9))
    t_act = torch.from_numpy(batch["act"].reshape(B))
    t_logp = torch.from_numpy(batch["logp"].reshape(B))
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
    return {"approx_kl": approx_kl, "entropy": ent_v, "pg_loss": pg_v, "value_loss": v_v,
            "clipfrac": float(np.mean(clipfracs)) if clipfracs else 0.0}


def training_conditions(args: Args, graph, options, tables):
    """The randomised :class:`~vega_core.rl.conditions.Conditions` of ``args.vehicles`` on the (folded)
    ``graph`` (None without ``vehicles``); each car's tables share ``tables``' topology."""
    if not args.vehicles:
        return None
    from vega_core.rl.conditions import Conditions, VehicleContext, training_vehicles

    cars = training_vehicles(args.vehicles)
    it = cars
    if args.progress:
        from rich.progress import track

        it = track(cars, description=f"{len(cars)} training cars")
    ctxs = tuple(VehicleContext.build(graph, v, options, base=tables) for v in it)
    return Conditions(ctxs, (args.reserve_min_pct, args.reserve_max_pct))


def warm_start(args: Args, dim: int):
    """The policy of ``args.init_policy`` (``"shipped"``: the shipped ``vega`` policy; ``"table2"``: the Table II
    policy shipped before issue 15) widened to ``dim`` inputs (:meth:`~vega_core.rl.policy.MaskedPolicy.widened_from`)."""
    from vega_core.rl import DEFAULT_POLICY, TABLE2_POLICY
    from vega_core.rl.policy import MaskedPolicy

    path = {"shipped": DEFAULT_POLICY, "table2": TABLE2_POLICY}.get(args.init_policy) or Path(args.init_policy)
    src, meta = MaskedPolicy.load(path)
    if src.hidden != args.hidden:
        raise ValueError(f"--init-policy {path} has hidden width {src.hidden}, this run {args.hidden}: "
                         f"give --hidden {src.hidden}")
    src_set = meta.get("args", {}).get("action_set")
    if src_set and src_set != args.action_set:
        raise ValueError(f"--init-policy {path} was trained with the {src_set!r} action set, this run uses "
                         f"{args.action_set!r}")
    return MaskedPolicy.widened_from(src, dim)
