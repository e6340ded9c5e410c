"""Randomised training conditions (issue 15): the car, the reserve and the initial SoC of each episode.

One policy for every car: each training episode of :class:`~vega_core.rl.env.EVRoutingEnv` draws a
:class:`VehicleContext` (the car's edge energies on the graph, with terrain when the graph has it, its charging
table under each site's power, and its :func:`~vega_core.rl.features.vehicle_features`) and a reserve, which is
also the arrival minimum. The policy sees the car through the ``"vehicle"`` observation slots.

:func:`training_vehicles` chooses the cars: ``"library:N"`` takes N cars of the vehicle library spread evenly
over its flat-road consumption at 100 km/h (so the lightest and the heaviest consumers are in), holding out the
benchmark's five cars (:data:`HELD_OUT`) so that every vehicle the benchmark drives is unseen in training.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vega_core.energy.physics import VehicleParams
from vega_core.rl.features import GraphTables, vehicle_features

#: the five cars of ``benchmarks/bench_vehicles_agent.py`` (its ``DEFAULT_VEHICLES``), never trained on
HELD_OUT = ("model 3", "ioniq 5", "f-150 lightning", "bolt ev", "lucid air")


@dataclass(frozen=True)
class VehicleContext:
    """One car on one (folded) graph: what an episode needs to drive it.

    Attributes
    ----------
    name : str                   the car's name
    tables : GraphTables         per-(graph, car) tables (edge energies for this car)
    site_charging : SiteCharging the car's charging table on the graph (site power per the options)
    features : (4,) float64      :func:`vega_core.rl.features.vehicle_features`
    """

    name: str
    tables: GraphTables
    site_charging: object
    features: np.ndarray

    @classmethod
    def build(cls, graph, vehicle: VehicleParams, options, base: GraphTables | None = None) -> VehicleContext:
        """The context of ``vehicle`` on ``graph`` under ``options`` (``base``: tables of another car on the same
        graph whose topology arrays are shared)."""
        from vega_core.planners.simulate import charging_table

        tables = GraphTables.build(graph, vehicle) if base is None else base.for_vehicle(graph, vehicle)
        return cls(vehicle.name, tables, charging_table(graph, vehicle, options), vehicle_features(vehicle))


@dataclass(frozen=True)
class Conditions:
    """What each sampled training episode draws.

    Attributes
    ----------
    contexts : tuple of VehicleContext   the cars, drawn uniformly
    reserve_range_pct : (float, float)   the reserve (and arrival minimum) of the episode, uniform, %
    """

    contexts: tuple[VehicleContext, ...]
    reserve_range_pct: tuple[float, float] = (0.0, 20.0)

    def __post_init__(self) -> None:
        if not self.contexts:
            raise ValueError("training conditions need at least one vehicle")
        lo, hi = self.reserve_range_pct
        if not 0.0 <= lo <= hi < 50.0:
            raise ValueError(f"reserve range {self.reserve_range_pct} must satisfy 0 <= low <= high < 50 %")

    def draw(self, rng: np.random.Generator) -> tuple[VehicleContext, float]:
        """``(context, reserve_pct)`` of one episode."""
        ctx = self.contexts[int(rng.integers(len(self.contexts)))]
        lo, hi = self.reserve_range_pct
        return ctx, float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def training_vehicles(spec: str) -> list[VehicleParams]:
    """The cars of a training run.

    ``spec``: ``"library:N"`` (N library cars at evenly spaced quantiles of the flat-road consumption at
    100 km/h, the :data:`HELD_OUT` cars and their variants excluded; the shipped presets are not library cars, nor
    the European presets of the road-load rule),
    or a comma-separated list of vehicle names / preset keys / JSON files (:func:`load_vehicle`).
    """
    from vega_core.vehicles.load import load_vehicle

    spec = spec.strip()
    if not spec:
        raise ValueError("no training vehicles: give 'library:N' or a comma-separated list of vehicles")
    if not spec.startswith("library:"):
        return [load_vehicle(s.strip()) for s in spec.split(",") if s.strip()]
    try:
        n = int(spec.split(":", 1)[1])
    except ValueError:
        raise ValueError(f"training vehicles {spec!r}: use 'library:N' with N a whole number") from None
    from vega_core.vehicles.library import catalog

    # the cars with measured (EPA coast-down) road load: the European presets of the rule (issue 27) are left out,
    # so the training set is what it was when the shipped policy was trained
    pool = [e.vehicle for e in catalog() if not e.shipped and not _held_out(e.name) and "market" not in e.info]
    if not 1 <= n <= len(pool):
        raise ValueError(f"training vehicles {spec!r}: the library has {len(pool)} cars outside the held-out "
                         f"benchmark ones; ask for 1 to {len(pool)}")
    cons = np.array([vehicle_features(v)[0] for v in pool])
    order = np.argsort(cons, kind="stable")
    picks = np.unique(np.round(np.linspace(0, len(pool) - 1, n)).astype(int))
    return [pool[int(order[i])] for i in picks]


def _held_out(name: str) -> bool:
    low = name.lower()
    return any(h in low for h in HELD_OUT)
