"""The options every planner honours (:class:`PlanOptions`): defaults a driver expects, :meth:`PlanOptions.paper`
the paper's lab setting.

This module imports nothing heavy (no numpy), so the CLI can show every default in ``--help`` at once.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields


def _np_types(*names: str) -> tuple[type, ...]:
    """numpy's scalar types of these names where numpy is loaded (no numpy value can exist before)."""
    np = sys.modules.get("numpy")
    return tuple(getattr(np, n) for n in names) if np is not None else ()


#: ambient temperatures :class:`PlanOptions` accepts, deg C (outside: a unit mistake, e.g. Fahrenheit or K)
AMBIENT_RANGE_C = (-40.0, 55.0)


@dataclass(frozen=True)
class PlanOptions:
    """Options every planner honours. The defaults are what a driver expects; :meth:`paper` is the paper's
    lab setting.

    Attributes
    ----------
    initial_soc_pct : float   SoC at the start, % (0-100)
    reserve_pct : float       minimum SoC anywhere along the trip, so also on arrival at every charger, %
                              (default 10; paper: 0)
    charge_cap_pct : float    stops never charge above this SoC, % (default and paper: 80)
    stop_overhead_min : float fixed minutes per charging stop: park, plug, pay (default 5; paper: 0)
    arrive_pct : float        minimum SoC on arrival at the destination, % (default 10; paper: 0); the
                              destination floor is ``max(arrive_pct, reserve_pct)``
    site_power : bool         charge at each site's own power, ``min(vehicle curve, site kW, DC max)``
                              (default True; paper: False, one curve for every site)
    chargers : str or None    charger list: ``"2022"``, ``"2026"``, for France ``"irve"`` / ``"all"``, or a source
                              key (None: the most recent
                              list covering the region; paper: ``"2022"``). Selects the graph in
                              :func:`~vega_core.planners.api.plan_places`; :func:`~vega_core.planners.api.plan`
                              checks that the given graph was built with it.
    terrain : bool            grade-aware energy from the graph's elevation profile (default True; paper and
                              ``--flat``: False, flat roads)
    ambient_c : float or None ambient temperature, deg C: the auxiliary power then follows the fitted HVAC curve
                              (:mod:`vega_core.energy.climate`); None keeps the vehicle's constant ``P_aux``
    """

    initial_soc_pct: float = 80.0
    reserve_pct: float = 10.0
    charge_cap_pct: float = 80.0
    stop_overhead_min: float = 5.0
    arrive_pct: float = 10.0
    site_power: bool = True
    chargers: str | None = None
    terrain: bool = True
    ambient_c: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("site_power", "terrain"):
                if not isinstance(v, (bool, *_np_types('bool_'))):
                    raise ValueError(f"PlanOptions.{f.name} must be true or false, got {v!r}")
                continue
            if f.name == "ambient_c" and v is None:
                continue
            if f.name == "chargers":
                if v is not None and not (isinstance(v, str) and v.strip()):
                    raise ValueError(f"PlanOptions.chargers must be None, 2022, 2026, irve, all or a source key, "
                                     f"got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, *_np_types('integer', 'floating'))):
                raise ValueError(f"PlanOptions.{f.name} must be a number, got {v!r} ({type(v).__name__})")
            if not math.isfinite(v):
                raise ValueError(f"PlanOptions.{f.name} must be a finite number, got {v!r}: give a real value")
        if not 0.0 <= self.initial_soc_pct <= 100.0:
            raise ValueError(f"initial SoC {self.initial_soc_pct}% is outside 0-100 %")
        if not 0.0 <= self.reserve_pct < 100.0:
            raise ValueError(f"reserve {self.reserve_pct}% is outside 0-100 %")
        if not 0.0 < self.charge_cap_pct <= 100.0:
            raise ValueError(f"charge cap {self.charge_cap_pct}% is outside (0, 100] %")
        if self.reserve_pct >= self.charge_cap_pct:
            raise ValueError(f"reserve {self.reserve_pct}% must be below the charge cap {self.charge_cap_pct}%")
        if self.initial_soc_pct < self.reserve_pct:
            raise ValueError(f"initial SoC {self.initial_soc_pct}% is below the reserve {self.reserve_pct}%")
        if self.stop_overhead_min < 0:
            raise ValueError("stop overhead must be >= 0 minutes")
        if not 0.0 <= self.arrive_pct <= 100.0:
            raise ValueError(f"arrival minimum {self.arrive_pct}% is outside 0-100 %")
        if self.ambient_c is not None and not AMBIENT_RANGE_C[0] <= self.ambient_c <= AMBIENT_RANGE_C[1]:
            raise ValueError(f"ambient temperature {self.ambient_c} deg C is outside {AMBIENT_RANGE_C[0]:g} to "
                             f"{AMBIENT_RANGE_C[1]:g} deg C (give degrees Celsius)")

    @property
    def arrive_floor_pct(self) -> float:
        """The SoC floor at the destination, %: ``max(arrive_pct, reserve_pct)``."""
        return float(max(self.arrive_pct, self.reserve_pct))

    @classmethod
    def paper(cls, **changes) -> PlanOptions:
        """The paper's setting: reserve 0, arrival 0, no per-stop overhead, cap 80 %, start 80 %, the 2022
        charger list, one charging curve for every site, flat roads, constant auxiliary power. ``changes`` override fields (e.g. the start SoC)."""
        base = dict(initial_soc_pct=80.0, reserve_pct=0.0, charge_cap_pct=80.0, stop_overhead_min=0.0,
                    arrive_pct=0.0, site_power=False, chargers="2022", terrain=False, ambient_c=None)
        base.update(changes)
        return cls(**base)

    def is_paper(self) -> bool:
        """Whether these are exactly the paper's options (any start SoC)."""
        return self == PlanOptions.paper(initial_soc_pct=self.initial_soc_pct)
