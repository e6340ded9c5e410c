"""What a tab can choose from: the preset trips, the vehicles (:func:`default_vehicles`) and the planners'
order in the panels (:func:`ordered_planners`)."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from vega_core.energy.physics import VehicleParams

log = logging.getLogger(__name__)

#: preset trips: label -> (start place, goal place, region)
TRIP_PRESETS: dict[str, tuple[str, str, str]] = {
    "SF → NY": ("san francisco", "new york", "us"),
    "Paris → Toulouse": ("paris", "toulouse", "fr"),
    "Tokyo → Fukuoka": ("tokyo", "fukuoka", "jp"),
}
#: planners listed first, in this order (others follow in registry order)
PLANNER_ORDER = ("optimal", "astar", "dijkstra", "vega")


def ordered_planners(planners: dict) -> dict:
    """``planners`` with :data:`PLANNER_ORDER` first, the others after them in their own order."""
    first = [n for n in PLANNER_ORDER if n in planners]
    return {n: planners[n] for n in first + [n for n in planners if n not in first]}


def default_vehicles() -> dict[str, VehicleParams]:
    """The explorer's vehicle choices by label: the shipped presets (the paper's two Model 3 estimates) then the
    vehicle library (:mod:`vega_core.vehicles`, shipped with VEGA; left out, with a warning, where it cannot be
    read)."""
    from vega_core.energy.physics import list_presets
    from vega_core.vehicles.load import load_vehicle

    out: dict[str, VehicleParams] = {}
    for key in list_presets():
        vp = load_vehicle(key)
        out[vp.name if vp.name != "custom" else key] = vp
    try:
        from vega_core.vehicles.library import catalog

        for e in catalog():
            if not e.shipped:
                out.setdefault(f"{e.name} ({e.model_year})" if e.model_year else e.name, e.vehicle)
    except Exception as exc:  # noqa: BLE001 - the explorer still works with the shipped presets
        log.warning("vehicle library not available (%s): the explorer offers the shipped presets only", exc)
    return out


__all__ = ["PLANNER_ORDER", "TRIP_PRESETS", "default_vehicles", "ordered_planners"]
