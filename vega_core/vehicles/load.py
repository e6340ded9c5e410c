"""``load_vehicle``: a vehicle by name or file, the one entry for every ``--vehicle`` (CLI, API, batch, the
explorer, training).

It lives in the vehicle package, beside (not inside) :mod:`vega_core.energy`: a name may be a car of the
vehicle library (:func:`vega_core.vehicles.library.resolve`), and the physics never imports the vehicles (they
import it)."""

from __future__ import annotations

import json
from pathlib import Path

from vega_core.energy.physics import PRESETS_FILE, VehicleParams, _json_kind
from vega_core.vehicles.presets import preset_vehicle


def load_vehicle(spec: str | Path | None = None) -> VehicleParams:
    """A vehicle by name or file: a preset of ``assets/vehicles.json``, a JSON file, or a car of the vehicle
    library (:mod:`vega_core.vehicles`).

    Resolution order: an exact preset name; an existing JSON file; then the library by name (its exact key,
    else a unique case-insensitive match, see :func:`vega_core.vehicles.library.resolve`; an ambiguous name
    raises ``ValueError`` listing the candidates). The JSON file may be a flat parameter dict,
    ``{"vehicle": {...}}`` or ``{"params": {...}}`` (the output of ``vega pino estimate --save-vehicle``), or
    ``{"preset": NAME, ...}``: that preset with the file's parameters replacing its own (e.g. a PINO estimate
    of ``eta``, ``mu`` and ``P_aux_w``). Default: the paper's PINO estimate.
    """
    presets = json.loads(PRESETS_FILE.read_text())["presets"]
    if spec is None:
        spec = "model3-pino"
    elif not str(spec).strip():
        raise ValueError("empty vehicle name: give a preset (model3-pino), a library name such as \"ioniq 5\" "
                         "(vega vehicles list) or a JSON file")
    if str(spec) in presets:
        return preset_vehicle(str(spec), presets)
    p = Path(spec)
    if not p.is_file():
        if p.is_dir():
            raise ValueError(f"vehicle {str(spec)!r} is a folder: give a vehicle JSON file or a vehicle name")
        if p.suffix.lower() == ".json" or (p.parent != Path(".") and p.parent.is_dir()):  # a path, not a name
            raise ValueError(f"unknown vehicle {str(spec)!r}: no such JSON file (check the path), and not a "
                             f"vehicle name")
        from vega_core.vehicles.library import resolve  # lazy: the library is read only when a name needs it

        return resolve(str(spec)).vehicle
    try:
        d = json.loads(p.read_text(encoding="utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"vehicle file {p} is not valid JSON ({exc}): give a JSON object of vehicle "
                         "parameters (see assets/vehicles.json)") from exc
    except OSError as exc:
        raise ValueError(f"cannot read vehicle file {p}: {exc.strerror or exc}") from exc
    if not isinstance(d, dict):
        raise ValueError(f"vehicle file {p} holds a JSON {_json_kind(d)}, not an object of vehicle parameters "
                         "like {\"Cd\": 0.23, \"Crr\": 0.01, ...} (see assets/vehicles.json)")
    for key in ("vehicle", "params"):
        if isinstance(d.get(key), dict) and "Cd" in d[key]:
            d = d[key]
            break
    d = {k: v for k, v in d.items() if k not in ("notes", "source")}
    if "preset" in d:  # a preset with some parameters replaced
        base = d.pop("preset")
        if not isinstance(base, str) or Path(base).is_file():
            raise ValueError(f"vehicle file {p}: \"preset\" must name a preset or library vehicle, got {base!r}")
        d = {**load_vehicle(base).to_dict(), **d}
    d.setdefault("name", p.stem)
    return VehicleParams.from_dict(d)
