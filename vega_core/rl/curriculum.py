"""Short-to-long curriculum (paper eq. curriculum): D_s in {10, 25, 50, 100, 200, 300} km, then long routes.

Start/goal pairs are sampled inside the largest strongly connected component of the graph so that every
pair is reachable. A stage ``s`` (1-based) samples pairs whose haversine distance is within ``tol`` of D_s;
the final "long" stage samples D uniformly in ``[300, long_max_km]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vega_core.geo import EARTH_RADIUS_KM, unit_xyz
from vega_core.rl.features import GraphTables

STAGES_KM: tuple[float, ...] = (10.0, 25.0, 50.0, 100.0, 200.0, 300.0)  #: paper's six stages, km


class PairSampler:
    """Samples (start, goal) node pairs at a given haversine distance inside the giant component."""

    def __init__(self, tables: GraphTables) -> None:
        from scipy.spatial import cKDTree

        self.tables = tables
        self.nodes = tables.giant
        self.xyz = unit_xyz(tables.lat_deg[self.nodes], tables.lon_deg[self.nodes])
        self.tree = cKDTree(self.xyz)

    def sample(self, rng: np.random.Generator, d_km: float, tol: float = 0.2, tries: int = 64) -> tuple[int, int]:
        """A pair with distance in ``[d_km (1 - tol), d_km (1 + tol)]``; raises when the graph has none."""
        if d_km <= 0:
            raise ValueError(f"pair distance must be > 0 km, got {d_km}")
        lo, hi = d_km * (1.0 - tol), d_km * (1.0 + tol)
        n = self.nodes.shape[0]
        for _ in range(tries):
            i = int(rng.integers(n))
            if hi <= 500.0:
                chord = 2.0 * np.sin(hi / (2.0 * EARTH_RADIUS_KM))
                cand = np.asarray(self.tree.query_ball_point(self.xyz[i], chord), dtype=np.int64)
            else:
                cand = rng.integers(n, size=min(n, 4096))
            if cand.size == 0:
                continue
            d = self.tables.dist_km(self.nodes[cand], int(self.nodes[i]))
            ok = cand[(d >= lo) & (d <= hi)]
            if ok.size:
                return int(self.nodes[i]), int(self.nodes[ok[rng.integers(ok.size)]])
        raise ValueError(f"no start/goal pair at {d_km:g} km (+-{tol:.0%}) found in region {self.tables.region!r} "
                         f"after {tries} tries: use a shorter distance")


@dataclass
class Curriculum:
    """Stage schedule over training progress in [0, 1].

    Attributes
    ----------
    stages_km : tuple of float   distances of the short stages, km
    long_max_km : float          upper distance of the final long stage, km (paper: 3000)
    fractions : tuple of float   share of training progress per stage (short stages then long), sums to 1
    replay_prob : float          probability of sampling an earlier stage (limits forgetting)
    tol : float                  relative distance tolerance of a stage
    """

    stages_km: tuple[float, ...] = STAGES_KM
    long_max_km: float = 3000.0
    fractions: tuple[float, ...] = (0.06, 0.08, 0.1, 0.12, 0.14, 0.15, 0.35)
    replay_prob: float = 0.2
    tol: float = 0.2
    stage: int = field(default=1)

    def __post_init__(self) -> None:
        if len(self.fractions) != len(self.stages_km) + 1:
            raise ValueError(f"curriculum needs {len(self.stages_km) + 1} fractions (short stages + long), "
                             f"got {len(self.fractions)}")
        if abs(sum(self.fractions) - 1.0) > 1e-6 or min(self.fractions) < 0:
            raise ValueError("curriculum fractions must be >= 0 and sum to 1")

    @property
    def n_stages(self) -> int:
        return len(self.stages_km) + 1

    def stage_at(self, progress: float) -> int:
        """Stage (1-based) for training progress in [0, 1]."""
        edges = np.cumsum(self.fractions)
        return int(min(self.n_stages, np.searchsorted(edges, progress, side="right") + 1))

    def distance_for(self, rng: np.random.Generator, stage: int) -> float:
        if stage <= len(self.stages_km):
            return float(self.stages_km[stage - 1])
        lo = min(self.stages_km[-1], self.long_max_km)
        return float(rng.uniform(lo, self.long_max_km))

    def make_sampler(self, pairs: PairSampler):
        """``sampler(rng) -> (start, goal, stage)`` reading the current :attr:`stage` at every call."""

        def sampler(rng: np.random.Generator):
            s = self.stage
            if s > 1 and rng.random() < self.replay_prob:
                s = int(rng.integers(1, s))
            d = self.distance_for(rng, s)
            try:
                a, b = pairs.sample(rng, d, self.tol)
            except ValueError:  # small region (e.g. tests): fall back to the largest feasible short stage
                a, b = pairs.sample(rng, self.stages_km[0], 0.5)
            return a, b, s

        sampler.curriculum = self  # vega_core.rl.vector sets the stage of a worker's copy through this
        return sampler
