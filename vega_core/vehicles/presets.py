"""The shipped presets (``assets/vehicles.json``: ``model3-pino``, ``model3-factory``) as vehicle parameters, for
:func:`vega_core.vehicles.load.load_vehicle` and the catalogue (:func:`vega_core.vehicles.library.shipped_entries`),
below both."""

from __future__ import annotations

import json

from vega_core.energy.physics import PRESETS_FILE, VehicleParams


def preset_vehicle(key: str, presets: dict | None = None) -> VehicleParams:
    """The shipped preset ``key`` (``presets``: the ``"presets"`` object of ``assets/vehicles.json``, read when not
    given). Raises ``KeyError`` for a key that is not a preset (:func:`vega_core.energy.physics.list_presets`)."""
    if presets is None:
        presets = json.loads(PRESETS_FILE.read_text())["presets"]
    d = dict(presets[key])
    d.pop("notes", None)
    d.pop("source", None)
    return VehicleParams.from_dict(d)
