"""The explorer's process-wide plan queue: one bounded FIFO of plan jobs shared by every tab.

- :class:`PlanQueue` holds at most ``max_pending`` waiting jobs, at most one per key (a tab): a new request
  from the same tab replaces its waiting job in place (it keeps its position). ``workers`` threads take jobs
  in order; a full queue, or a process RSS above ``max_rss_mb``, refuses a new job with
  :class:`QueueRefused` (its message says why and what to do).
- Every change (submit, replace, cancel, start) reports the new position ``(k, n)`` to each waiting job's
  ``on_position`` callback, so a tab can show "queued: position k of n".
- :func:`rss_mb` is the process's current resident set size.

Memory stays bounded because the planners of all jobs run in one shared pool of ``workers`` threads
(:attr:`PlanQueue.planner_pool`): however many tabs plan, at most ``workers`` searches (and their search
workspaces) exist at once; waiting jobs are a few bytes each.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Hashable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field


class QueueRefused(RuntimeError):
    """A job was not queued: the queue is full or the server is above its memory bound."""


def rss_mb() -> float:
    """Current resident set size of this process, MB (0.0 where it cannot be read)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        import os

        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        try:
            import psutil

            return psutil.Process().memory_info().rss / 2**20
        except Exception:  # no /proc and no psutil: no memory bound
            return 0.0


@dataclass
class _Entry:
    key: Hashable
    run: Callable[[], None]
    on_position: Callable[[int, int], None] | None = None
    on_cancel: Callable[[], None] | None = None
    t_submit: float = field(default_factory=time.perf_counter)


class PlanQueue:
    """Bounded FIFO of plan jobs served by ``workers`` threads.

    Parameters
    ----------
    workers : int
        Worker threads (jobs run at once) and planner threads (searches run at once), >= 1.
    max_pending : int, optional
        Waiting jobs at most (default ``4 * workers``), >= 1.
    max_rss_mb : float, optional
        Soft memory bound: refuse new jobs while the process RSS is above it (default: none).
    """

    def __init__(self, workers: int, max_pending: int | None = None, max_rss_mb: float | None = None) -> None:
        self._lock = threading.Condition()
        self._pending: deque[_Entry] = deque()
        self._running: dict[Hashable, _Entry] = {}
        self._threads: list[threading.Thread] = []
        self._closed = False
        self._pool: ThreadPoolExecutor | None = None
        self.stats = {"submitted": 0, "replaced": 0, "cancelled": 0, "refused_full": 0, "refused_memory": 0,
                      "done": 0, "max_pending": 0, "max_running": 0}
        self.configure(workers, max_pending, max_rss_mb)

    # ------------------------------------------------------------------ configuration
    def configure(self, workers: int, max_pending: int | None = None, max_rss_mb: float | None = None) -> None:
        """Set the number of workers (threads start on demand), the queue bound and the memory bound."""
        workers = int(workers)
        if workers < 1:
            raise ValueError(f"plan workers must be >= 1 (got {workers})")
        if max_pending is not None and int(max_pending) < 1:
            raise ValueError(f"the plan queue bound must be >= 1 (got {max_pending})")
        if max_rss_mb is not None and not (max_rss_mb > 0 and max_rss_mb < float("inf")):
            raise ValueError(f"--max-rss-mb must be a positive number of MB (got {max_rss_mb})")
        with self._lock:
            old = getattr(self, "workers", None)
            self.workers = workers
            self.max_pending = int(max_pending) if max_pending is not None else 4 * workers
            self.max_rss_mb = float(max_rss_mb) if max_rss_mb is not None else None
            if old != workers and self._pool is not None:
                self._pool.shutdown(wait=False)  # running searches finish; new ones use the new pool
                self._pool = None
            self._lock.notify_all()  # surplus workers exit

    @property
    def planner_pool(self) -> ThreadPoolExecutor:
        """The shared pool the planners of every job run in (``workers`` threads)."""
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="vega-planner")
            return self._pool

    # ------------------------------------------------------------------ jobs
    def submit(self, key: Hashable, run: Callable[[], None], on_position: Callable[[int, int], None] | None = None,
               on_cancel: Callable[[], None] | None = None) -> tuple[int, int]:
        """Queue ``run`` for ``key`` (replacing its waiting job, if any); returns its position ``(k, n)``.

        Raises
        ------
        QueueRefused
            when the queue holds ``max_pending`` jobs, or the process RSS is above ``max_rss_mb``.
        """
        replaced = None
        with self._lock:
            if self._closed:
                raise QueueRefused("the server is shutting down")
            entry = _Entry(key, run, on_position, on_cancel)
            idx = next((i for i, e in enumerate(self._pending) if e.key == key), None)
            if idx is not None:
                replaced = self._pending[idx]
                self._pending[idx] = entry
                self.stats["replaced"] += 1
            else:
                if len(self._pending) >= self.max_pending:
                    self.stats["refused_full"] += 1
                    raise QueueRefused(f"the server is busy: {len(self._pending)} plans are waiting (limit "
                                       f"{self.max_pending}) and {len(self._running)} running; try again in a "
                                       "moment")
                if self.max_rss_mb is not None:
                    mb = rss_mb()
                    if mb > self.max_rss_mb:
                        self.stats["refused_memory"] += 1
                        raise QueueRefused(f"the server is above its memory bound ({mb:,.0f} MB > "
                                           f"{self.max_rss_mb:,.0f} MB); try again in a moment")
                self._pending.append(entry)
            self.stats["submitted"] += 1
            self.stats["max_pending"] = max(self.stats["max_pending"], len(self._pending))
            self._spawn_workers()
            self._lock.notify()
            pos = self._position_locked(key)
        if replaced is not None and replaced.on_cancel is not None:
            replaced.on_cancel()
        self._report()
        return pos

    def cancel(self, key: Hashable) -> bool:
        """Drop the waiting job of ``key``; True when there was one (a running job is not interrupted)."""
        with self._lock:
            entry = next((e for e in self._pending if e.key == key), None)
            if entry is None:
                return False
            self._pending.remove(entry)
            self.stats["cancelled"] += 1
        if entry.on_cancel is not None:
            entry.on_cancel()
        self._report()
        return True

    def position(self, key: Hashable) -> tuple[int, int] | None:
        """``(k, n)``: ``key`` waits at position k (1-based) of n waiting jobs; None if it is not waiting."""
        with self._lock:
            return self._position_locked(key)

    def is_running(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._running

    @property
    def n_pending(self) -> int:
        return len(self._pending)

    @property
    def n_running(self) -> int:
        return len(self._running)

    def close(self) -> None:
        """Stop the workers after their current job; waiting jobs are cancelled."""
        with self._lock:
            self._closed = True
            dropped = list(self._pending)
            self._pending.clear()
            self._lock.notify_all()
            pool, self._pool = self._pool, None
        for e in dropped:
            if e.on_cancel is not None:
                e.on_cancel()
        if pool is not None:
            pool.shutdown(wait=False)

    # ------------------------------------------------------------------ internals
    def _position_locked(self, key: Hashable) -> tuple[int, int] | None:
        for i, e in enumerate(self._pending):
            if e.key == key:
                return i + 1, len(self._pending)
        return None

    def _report(self) -> None:
        """Tell every waiting job its position (outside the lock: the callbacks update GUIs)."""
        with self._lock:
            snap = [(e, i + 1, len(self._pending)) for i, e in enumerate(self._pending)]
        for e, k, n in snap:
            if e.on_position is not None:
                try:
                    e.on_position(k, n)
                except Exception:  # a closed tab must not stop the queue
                    pass

    def _spawn_workers(self) -> None:
        self._threads = [t for t in self._threads if t.is_alive()]
        while len(self._threads) < self.workers:
            t = threading.Thread(target=self._worker, name=f"vega-plan-{len(self._threads)}", daemon=True)
            self._threads.append(t)
            t.start()

    def _worker(self) -> None:
        me = threading.current_thread()
        while True:
            with self._lock:
                while not self._pending and not self._closed and self._threads.index(me) < self.workers:
                    self._lock.wait()
                if self._closed or self._threads.index(me) >= self.workers:
                    self._threads.remove(me)
                    return
                entry = self._pending.popleft()
                self._running[entry.key] = entry
                self.stats["max_running"] = max(self.stats["max_running"], len(self._running))
            self._report()
            try:
                entry.run()
            except Exception:  # the job reports its own errors; the worker carries on
                pass
            finally:
                with self._lock:
                    self._running.pop(entry.key, None)
                    self.stats["done"] += 1


__all__ = ["PlanQueue", "QueueRefused", "rss_mb"]
