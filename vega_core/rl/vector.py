"""Environments stepped in lock-step, in this process or split over worker processes (issue 15: faster training).

:class:`EnvGroup` steps a list of :class:`~vega_core.rl.env.EVRoutingEnv` with one action each, resets an
environment when its episode ends (the returned observation is then the new episode's first) and keeps the
episode bookkeeping (return, length, outcome, the route of the last episode), so a worker returns everything the
trainer logs. :class:`VecEnv` is what the trainer uses: ``workers=0`` runs one group in this process,
``workers=k`` forks ``k`` processes that each own a contiguous slice of the environments (the graph tables built
before the fork are shared copy-on-write, nothing is pickled but actions and observations). Results do not
depend on ``workers``: every environment keeps its own seeded generator.

``VecEnv.timing()`` gives the seconds spent in ``env.step`` and ``env.reset`` (summed over the groups; with
workers they overlap in wall time), which ``benchmarks/bench_rl_throughput.py`` reports.
"""

from __future__ import annotations

import multiprocessing as mp
import time
import traceback
from collections.abc import Callable

import numpy as np

MAX_ROUTE = 20000  #: nodes kept of an episode's route (for the rerun sample roll-out)


class EnvGroup:
    """Environments stepped together, auto-reset, with per-episode bookkeeping.

    Parameters
    ----------
    envs : list of EVRoutingEnv
    """

    def __init__(self, envs: list) -> None:
        if not envs:
            raise ValueError("an environment group needs at least one environment")
        self.envs = envs
        self.dim = envs[0].obs_dim
        n = len(envs)
        self.ep_ret = np.zeros(n)
        self.ep_len = np.zeros(n, dtype=np.int64)
        self.routes: list[list[int]] = [[] for _ in envs]
        self.socs: list[list[float]] = [[] for _ in envs]
        self.timing = {"step_s": 0.0, "reset_s": 0.0, "steps": 0, "resets": 0}

    def _start(self, i: int, **kw) -> np.ndarray:
        t0 = time.perf_counter()
        o, _ = self.envs[i].reset(**kw)
        self.timing["reset_s"] += time.perf_counter() - t0
        self.timing["resets"] += 1
        self.ep_ret[i], self.ep_len[i] = 0.0, 0
        self.routes[i], self.socs[i] = [self.envs[i].node], [self.envs[i].soc]
        return o

    def _masks(self) -> np.ndarray:
        return np.stack([e.action_masks() for e in self.envs])

    def reset(self, seeds: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(obs (n, D), masks (n, 9))`` of fresh episodes (``seeds``: one per environment, or None)."""
        obs = np.stack([self._start(i, seed=None if seeds is None else int(seeds[i])) for i in range(len(self.envs))])
        return obs, self._masks()

    def step(self, actions: np.ndarray, stage: int | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """One step of every environment: ``(obs (n, D), masks (n, 9), rewards (n,), dones (n,), finished)``.

        ``finished`` holds one dict per episode that ended in this step (``return``, ``length``, ``success``,
        ``depleted``, ``stage``, ``d0``, ``vehicle``, ``route``, ``soc``); its environment has been reset.
        ``stage``: the curriculum stage new episodes are sampled from (a sampler made by
        :meth:`vega_core.rl.curriculum.Curriculum.make_sampler`; the worker processes hold their own copy).
        """
        if stage is not None:
            for e in self.envs:
                cur = getattr(e.sampler, "curriculum", None)
                if cur is not None:
                    cur.stage = int(stage)
        n = len(self.envs)
        obs = np.empty((n, self.dim))
        rew = np.empty(n)
        done = np.zeros(n, dtype=bool)
        finished: list[dict] = []
        t0 = time.perf_counter()
        for i, e in enumerate(self.envs):
            o, r, term, trunc, info = e.step(int(actions[i]))
            self.ep_ret[i] += r
            self.ep_len[i] += 1
            if len(self.routes[i]) < MAX_ROUTE:
                self.routes[i].append(e.node)
                self.socs[i].append(e.soc)
            rew[i] = r
            if term or trunc:
                done[i] = True
                finished.append({"return": float(self.ep_ret[i]), "length": int(self.ep_len[i]),
                                 "success": bool(info["arrived"]), "depleted": bool(info["depleted"]),
                                 "stage": int(e.stage), "d0": float(e.d0),
                                 "vehicle": e.vehicle_name, "route": self.routes[i], "soc": self.socs[i]})
                self.timing["step_s"] += time.perf_counter() - t0
                o = self._start(i)
                t0 = time.perf_counter()
            obs[i] = o
        self.timing["step_s"] += time.perf_counter() - t0
        self.timing["steps"] += n
        return obs, self._masks(), rew, done, finished

    def rng_states(self) -> list[dict]:
        """The environments' numpy generator states (for checkpoints)."""
        return [e.np_random.bit_generator.state for e in self.envs]

    def set_rng_states(self, states: list[dict]) -> tuple[np.ndarray, np.ndarray]:
        """Restore generator states and start new episodes from them: ``(obs, masks)``."""
        for e, s in zip(self.envs, states, strict=True):
            e.np_random.bit_generator.state = s
        return np.stack([self._start(i) for i in range(len(self.envs))]), self._masks()


def _worker(conn, make_env: Callable[[int], object], indices: list[int]) -> None:
    try:
        group = EnvGroup([make_env(i) for i in indices])
        conn.send(("ok", None))
    except Exception:  # noqa: BLE001 - reported to the parent, which raises
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            cmd, arg = conn.recv()
        except EOFError:
            return
        if cmd == "close":
            return
        try:
            if cmd == "timing":
                out = dict(group.timing)
            elif cmd == "rng_states":
                out = group.rng_states()
            else:  # reset / step / set_rng_states, arguments as a tuple
                out = getattr(group, cmd)(*arg)
            conn.send(("ok", out))
        except Exception:  # noqa: BLE001
            conn.send(("error", traceback.format_exc()))


class VecEnv:
    """``n_envs`` environments from ``make_env(i)``, in this process (``workers=0``) or in ``workers`` forked
    processes. The same calls as :class:`EnvGroup` (``reset``, ``step``, ``rng_states``, ``set_rng_states``),
    over all environments in index order, plus :meth:`timing` and :meth:`close`."""

    def __init__(self, make_env: Callable[[int], object], n_envs: int, workers: int = 0) -> None:
        if n_envs < 1:
            raise ValueError("n_envs must be >= 1")
        workers = int(workers)
        if workers < 0:
            raise ValueError("workers must be >= 0")
        self.n_envs = n_envs
        self.workers = min(workers, n_envs)
        self.group: EnvGroup | None = None
        self.conns: list = []
        self.procs: list = []
        if self.workers == 0:
            self.group = EnvGroup([make_env(i) for i in range(n_envs)])
            return
        if "fork" not in mp.get_all_start_methods():
            raise RuntimeError("worker processes need the 'fork' start method (Linux, macOS): use workers=0")
        ctx = mp.get_context("fork")
        self.slices = np.array_split(np.arange(n_envs), self.workers)
        for idx in self.slices:
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(child, make_env, [int(i) for i in idx]), daemon=True)
            p.start()
            child.close()
            self.conns.append(parent)
            self.procs.append(p)
        for c in self.conns:
            self._recv(c)

    def _recv(self, conn):
        try:
            status, out = conn.recv()
        except EOFError:
            self.close()
            raise RuntimeError("an environment worker process died (out of memory?)") from None
        if status != "ok":
            self.close()
            raise RuntimeError(f"an environment worker failed:\n{out}")
        return out

    def _call(self, cmd: str, args: list) -> list:
        for c, a in zip(self.conns, args, strict=True):
            c.send((cmd, a))
        return [self._recv(c) for c in self.conns]

    def reset(self, seeds: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        if self.group is not None:
            return self.group.reset(seeds)
        parts = self._call("reset", [(None if seeds is None else [seeds[i] for i in idx],) for idx in self.slices])
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def step(self, actions: np.ndarray, stage: int | None = None):
        if self.group is not None:
            return self.group.step(actions, stage)
        parts = self._call("step", [(np.asarray(actions)[idx], stage) for idx in self.slices])
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]), np.concatenate([p[3] for p in parts]),
                [f for p in parts for f in p[4]])

    def rng_states(self) -> list[dict]:
        if self.group is not None:
            return self.group.rng_states()
        return [s for part in self._call("rng_states", [0] * self.workers) for s in part]

    def set_rng_states(self, states: list[dict]) -> tuple[np.ndarray, np.ndarray]:
        if self.group is not None:
            return self.group.set_rng_states(states)
        parts = self._call("set_rng_states", [([states[i] for i in idx],) for idx in self.slices])
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def timing(self) -> dict:
        """Seconds in ``env.step`` / ``env.reset`` and their counts, summed over the groups."""
        if self.group is not None:
            return dict(self.group.timing)
        out: dict = {}
        for t in self._call("timing", [0] * self.workers):
            for k, v in t.items():
                out[k] = out.get(k, 0) + v
        return out

    def close(self) -> None:
        for c in self.conns:
            try:
                c.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
        self.conns, self.procs = [], []

    def __enter__(self) -> VecEnv:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
