"""The vehicle catalogue (shipped presets + the built library) and name resolution.

Every ``--vehicle NAME`` (CLI, API, batch) goes through :func:`vega_core.energy.physics.load_vehicle`, which
takes a shipped preset (``assets/vehicles.json``) or a JSON file first and asks :func:`resolve` otherwise.
:func:`resolve` builds the library on first use (like graphs; needs the sources, see ``vega data sources``) and
matches, case-insensitively:

1. a preset key or full name (``hyundai-ioniq-5-long-range-rwd-2022``, ``Kia EV6 GT AWD (2023)``);
2. a model name, with or without the make, spaces and punctuation ignored (``"ioniq 5"``, ``"id4"``,
   ``"Tesla Model Y"``): the model's one preset, else the preset its reviewed decision marks as the model's
   default (:attr:`vega_core.vehicles.join.Decision.default`);
3. words: the one preset whose key, name, make, model and year contain every word of the query (``"i4 m50
   20"``).

Several matches at the first tier that has any raise ``ValueError`` listing the candidates; none raises
``ValueError`` with the closest names. Nothing is guessed.
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import dataclass, field

import numpy as np

from vega_core.energy import charging
from vega_core.energy.physics import PRESETS_FILE, VehicleParams

#: SoC points (%) at which the paper's polynomial curve is shown for the shipped presets
PAPER_CURVE_SOC = tuple(float(s) for s in range(0, 101, 5))
#: the keys of :meth:`Entry.summary` (``vega vehicles list/show --json``)
SUMMARY_KEYS = ("key", "name", "make", "model", "variant", "model_year", "drivetrain", "Cd", "A_m2", "CdA_m2", "Crr",
                "m_kg", "eta", "mu", "P_aux_w", "B_kwh", "dc_max_kw", "charge_curve", "charge_curve_kind",
                "charger_efficiency", "default", "sources")


@dataclass(frozen=True)
class Entry:
    """One vehicle of the catalogue."""

    key: str
    name: str
    vehicle: VehicleParams
    sources: list = field(default_factory=list)
    make: str | None = None
    model: str | None = None
    variant: str | None = None
    model_year: int | None = None
    drivetrain: str | None = None
    default: bool = False
    shipped: bool = False
    """a shipped preset of ``assets/vehicles.json`` (not built from data)"""
    info: dict = field(default_factory=dict)
    """the library record's fit, frontal-area rule, curve kind, note"""

    @property
    def charge_curve_points(self) -> list[list[float]]:
        """``[[soc_pct, kW], ...]``: the vehicle's own curve, or the paper's polynomial sampled (shipped presets)."""
        if self.vehicle.charge_curve is not None:
            return [list(p) for p in self.vehicle.charge_curve]
        soc = np.asarray(PAPER_CURVE_SOC)
        kw = charging.power_kw(charging.DEFAULT_CHARGING_CURVE, self.vehicle.battery_kwh, soc)
        if self.vehicle.dc_max_kw:
            kw = np.minimum(kw, self.vehicle.dc_max_kw)
        return [[float(s), round(float(k), 1)] for s, k in zip(soc, kw, strict=True)]

    def summary(self) -> dict:
        """The public record (:data:`SUMMARY_KEYS`; ``vega vehicles show --json``)."""
        v = self.vehicle
        kind = self.info.get("charge_curve_kind") or ("paper polynomial (Sec. V-A), sampled" if self.shipped else None)
        out = {"key": self.key, "name": self.name, "make": self.make, "model": self.model, "variant": self.variant,
               "model_year": self.model_year, "drivetrain": self.drivetrain, "Cd": v.Cd, "A_m2": v.A_m2,
               "CdA_m2": v.Cd * v.A_m2, "Crr": v.Crr, "m_kg": v.m_kg, "eta": v.eta, "mu": v.mu, "P_aux_w": v.P_aux_w,
               "B_kwh": v.battery_kwh, "dc_max_kw": v.dc_max_kw, "charge_curve": self.charge_curve_points,
               "charge_curve_kind": kind, "charger_efficiency": v.charger_efficiency, "default": self.default,
               "sources": self.sources}
        for k in ("fit", "area_rule", "cd_published", "note"):
            if k in self.info:
                out[k] = self.info[k]
        return out


def shipped_entries() -> list[Entry]:
    """The presets of ``assets/vehicles.json`` (``model3-pino``, ``model3-factory``) as catalogue entries."""
    from vega_core.energy.physics import load_vehicle

    presets = json.loads(PRESETS_FILE.read_text())["presets"]
    out = []
    for key, d in presets.items():
        vp = load_vehicle(key)
        out.append(Entry(key=key, name=vp.name, vehicle=vp, shipped=True, make="Tesla", drivetrain="AWD",
                         sources=[{"file": "assets/vehicles.json", "row": key, "key": d.get("source", ""),
                                   "fields": ["all"]}]))
    return out


def library_entries(lib: dict) -> list[Entry]:
    """The presets of a built library (:func:`vega_core.vehicles.build.load_or_build`)."""
    out = []
    for e in lib["presets"]:
        info = {k: e[k] for k in ("fit", "area_rule", "cd_published", "note", "charge_curve_kind", "CdA_m2",
                                  "vehicle_type") if k in e}
        out.append(Entry(key=e["key"], name=e["name"], vehicle=VehicleParams.from_dict(e["vehicle"]),
                         sources=e["sources"], make=e["make"], model=e["model"], variant=e["variant"],
                         model_year=e["model_year"], drivetrain=e["drivetrain"], default=bool(e["default"]),
                         info=info))
    return out


_CACHE: dict[str, list[Entry]] = {}


def catalog(build: bool = True) -> list[Entry]:
    """Shipped presets then library presets. ``build``: build the library when it is not cached (else only what
    is cached). Raises :class:`vega_core.data.sources.SourceError` when the library must be built and its sources
    cannot be fetched."""
    from vega_core.data.sources import source_identity
    from vega_core.vehicles.build import library_path, load_or_build
    from vega_core.vehicles.sources import CP_SOURCE, EPA_SOURCE, OED_SOURCE

    path = library_path({k: source_identity(k) for k in (EPA_SOURCE, OED_SOURCE, CP_SOURCE)})
    hit = _CACHE.get(str(path))
    if hit is not None and path.is_file():
        return hit
    if not build and not path.is_file():
        return shipped_entries()
    lib, path = load_or_build()
    entries = shipped_entries() + library_entries(lib)
    _CACHE.clear()
    _CACHE[str(path)] = entries
    return entries


def _tokens(text: str) -> list[str]:
    return re.findall(r"[a-z0-9]+", str(text or "").casefold().replace("+", " plus "))


def _compact(text: str | None) -> str:
    return "".join(_tokens(text or ""))


def _words(e: Entry) -> set[str]:
    return set(_tokens(" ".join(str(x) for x in (e.key, e.name, e.make, e.model, e.variant, e.model_year) if x)))


def search(text: str | None, entries: list[Entry] | None = None) -> list[Entry]:
    """Entries whose key, name, make, model, variant and year hold every word of ``text`` (all when empty)."""
    entries = catalog() if entries is None else entries
    q = _tokens(text or "")
    if not q:
        return list(entries)
    return [e for e in entries if set(q) <= _words(e) or _compact(text) in (_compact(e.key), _compact(e.model))]


def _listing(cands: list[Entry], limit: int = 15) -> str:
    shown = "; ".join(f"{e.key} ({e.name})" for e in cands[:limit])
    return shown + (f"; ... {len(cands) - limit} more" if len(cands) > limit else "")


def match(spec: str, entries: list[Entry]) -> Entry:
    """The entry ``spec`` names among ``entries`` (the tiers of the module docstring); ValueError otherwise."""
    s = " ".join(str(spec).split()).casefold()
    exact = [e for e in entries if s in (e.key.casefold(), " ".join(e.name.split()).casefold())]
    if len(exact) == 1:
        return exact[0]
    q = _compact(spec)
    if q:
        line = [e for e in entries if e.model and q in (_compact(e.model), _compact(f"{e.make} {e.model}"))]
        if len(line) == 1:
            return line[0]
        defaults = [e for e in line if e.default]
        if len({(e.make, e.model) for e in line}) == 1 and len(defaults) == 1:
            return defaults[0]
        if line:
            raise ValueError(f"vehicle {spec!r} is ambiguous: {len(line)} presets of that model and no single "
                             f"default: {_listing(line)}; give a key (vega vehicles list --search {spec!r})")
    words = search(spec, entries)
    if len(words) == 1:
        return words[0]
    if words:
        raise ValueError(f"vehicle {spec!r} is ambiguous: {len(words)} matches: {_listing(words)}; give one of "
                         f"these keys (vega vehicles list --search {spec!r})")
    close = difflib.get_close_matches(s, [e.key for e in entries] + [e.name.casefold() for e in entries], n=5,
                                      cutoff=0.5)
    hint = f"; close: {', '.join(close)}" if close else ""
    raise ValueError(f"unknown vehicle {spec!r}: not a preset, a library car or a JSON file{hint} (see "
                     "'vega vehicles list --search TEXT', or give a path to a vehicle JSON file)")


def resolve(spec: str) -> Entry:
    """The catalogue entry ``spec`` names (see the module docstring).

    Raises
    ------
    ValueError
        for an unknown or ambiguous name (the message lists candidates), or when the library is needed and
        cannot be built (its sources missing: the message says how to get them).
    """
    from vega_core.data.sources import SourceError

    shipped = shipped_entries()
    s = " ".join(str(spec).split()).casefold()
    for e in shipped:  # a shipped preset by key or name needs no library
        if s in (e.key.casefold(), " ".join(e.name.split()).casefold()):
            return e
    try:
        entries = catalog()
    except SourceError as exc:
        try:
            return match(spec, shipped)
        except ValueError:
            raise ValueError(f"unknown vehicle {spec!r}: not a shipped preset ({', '.join(e.key for e in shipped)})"
                             f" or a JSON file, and the vehicle library cannot be built ({exc})") from exc
    return match(spec, entries)
