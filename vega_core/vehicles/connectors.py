"""Plugs per car: the connector names, the market rule, the North American NACS adapter rule, the library's rule
and the ``--connectors`` parser ([docs/vehicles.md](../../docs/vehicles.md), "Plugs").

A vehicle's :attr:`~vega_core.energy.physics.VehicleParams.connectors` lists the DC and AC plugs of the car *as
sold in its market* (the library's cars are EPA-tested, North American cars: CCS1 or NACS DC, J1772 = Type 1 AC);
empty means unknown, i.e. any plug. :func:`accepted_connectors` gives the plugs a plan in a region may use:

1. **Market rule** (:func:`market_version`): the same model as sold in the region's market. North America: CCS2
   -> CCS1, Type 2 -> Type 1 (AC). Europe: CCS1 -> CCS2, Type 1 -> Type 2 (AC), NACS (a Tesla) -> CCS2 + Type 2
   (AC) (the European Model 3 and Model Y, and the Model S and X since their 2021 update, charge through a CCS2
   inlet). Japan: CCS1/CCS2 -> CHAdeMO (the Japanese versions of CCS cars carry CHAdeMO), Type 2 -> Type 1 (AC),
   NACS stays (Tesla's own inlet in Japan). CHAdeMO stays everywhere (a Nissan Leaf is CHAdeMO in every market).
   A region of no known market (an ``osm:`` extract) keeps the car's plugs as listed.
2. **NACS adapter rule** (North America only, ``adapters=True``): a CCS1 car of one of
   :data:`NACS_ADAPTER_MAKES` also takes NACS: since 2024-2025 these makers' CCS1 cars gained access to Tesla
   Superchargers in North America through a NACS (SAE J3400) DC adapter, as announced by each maker. Conservative
   on purpose: a make not in the list keeps CCS1 only. Tesla's own CCS1 adapter for Teslas is not modelled.

The planners apply :func:`accepted_connectors` (adapters on) against each site's sockets in one place,
:mod:`vega_core.planners.charger_filter` (``PlanOptions.connectors`` overrides it); nothing in the physics reads it.
"""

from __future__ import annotations

import re

from vega_core.energy.physics import VehicleParams
from vega_core.vehicles.sources import CP_FILE, CP_SOURCE

#: every plug name, in the order a vehicle lists them
CONNECTORS: tuple[str, ...] = VehicleParams.CONNECTORS
CCS1, CCS2, CHADEMO, NACS, TYPE1, TYPE2 = CONNECTORS
#: the DC plugs (NACS carries AC too)
DC_CONNECTORS = (CCS1, CCS2, CHADEMO, NACS)
#: the AC-only plugs
AC_CONNECTORS = (TYPE1, TYPE2)

#: ``--connectors`` words (lower case, spaces, ``-``, ``_``, ``.``, ``/`` and parentheses dropped) -> plug names.
#: ``ccs`` / ``combo`` is the family: CCS1 and CCS2 (only one of them exists in a market).
ALIASES: dict[str, tuple[str, ...]] = {
    **{w: (CCS1, CCS2) for w in ("ccs", "combo", "ccscombo", "combinedchargingsystem")},
    **{w: (CCS1,) for w in ("ccs1", "combo1", "ccscombo1", "ccstype1", "j1772combo", "saecombo")},
    **{w: (CCS2,) for w in ("ccs2", "combo2", "ccscombo2", "ccstype2")},
    **{w: (CHADEMO,) for w in ("chademo",)},
    **{w: (NACS,) for w in ("nacs", "tesla", "j3400", "saej3400", "teslasupercharger", "supercharger")},
    **{w: (TYPE1,) for w in ("type1", "type1ac", "j1772", "saej1772", "t1")},
    **{w: (TYPE2,) for w in ("type2", "type2ac", "mennekes", "iec621962", "t2")},
}

#: markets of :func:`market_of`
NORTH_AMERICA, EUROPE, JAPAN = "north-america", "europe", "japan"
MARKETS = (NORTH_AMERICA, EUROPE, JAPAN)
#: a region key's first part (``us-core`` -> ``us``) or an ISO 3166 country code -> its market
REGION_MARKETS: dict[str, str] = {
    "us": NORTH_AMERICA, "usa": NORTH_AMERICA, "ca": NORTH_AMERICA, "na": NORTH_AMERICA,
    "jp": JAPAN, "jpn": JAPAN,
    **{c: EUROPE for c in ("fr", "fra", "eu", "de", "be", "nl", "lu", "ch", "at", "it", "es", "pt", "gb", "uk", "ie",
                           "dk", "no", "se", "fi", "is", "pl", "cz", "sk", "hu", "si", "hr", "ro", "bg", "gr", "ee",
                           "lv", "lt", "li", "mc", "ad", "sm", "mt", "cy")},
}

#: makes whose CCS1 cars take Tesla Superchargers in North America through a NACS adapter, as announced by the
#: maker (2024-2025); conservative: a make missing here keeps CCS1 only (docs/vehicles.md, "NACS adapter rule")
NACS_ADAPTER_MAKES: tuple[str, ...] = (
    "Ford", "Rivian", "Chevrolet", "Cadillac", "GMC", "Polestar", "Volvo", "Nissan", "Lucid", "Mercedes-Benz",
    "Hyundai", "Kia", "Genesis",
)

#: models whose DC plug is CHAdeMO in North America where the data are silent (the library's rule)
CHADEMO_MODELS: tuple[tuple[str, str], ...] = (("Nissan", "Leaf"), ("Mitsubishi", "i-MiEV"))


def _word(text: str) -> str:
    return re.sub(r"[\s\-_./()]+", "", str(text).casefold())


def valid_names() -> str:
    """The names and aliases ``--connectors`` takes, for messages."""
    return f"{', '.join(CONNECTORS)} (aliases: {', '.join(sorted(ALIASES))})"


def parse_connectors(text: str | list | tuple | None) -> tuple[str, ...]:
    """A user's plug list (``"CCS2,CHAdeMO"``; a list of words works too) as plug names in :data:`CONNECTORS`
    order, each once. Case-insensitive; spaces, ``-``, ``_`` and parentheses are ignored; the :data:`ALIASES`
    (``ccs`` / ``combo`` = CCS1 and CCS2, ``type2``, ``j1772``, ``tesla`` = NACS, ...) are taken.

    Raises
    ------
    ValueError
        for an empty list or an unknown name (the message lists the valid names).
    """
    parts = text.split(",") if isinstance(text, str) else list(text or ())
    words = [str(p).strip() for p in parts if str(p).strip()]
    if not words:
        raise ValueError(f"no plug given: give a comma-separated list such as 'CCS2,CHAdeMO'; valid: {valid_names()}")
    got: set[str] = set()
    bad = []
    for w in words:
        hit = ALIASES.get(_word(w))  # every canonical name is an alias of itself
        if hit is None:
            bad.append(w)
        else:
            got.update(hit)
    if bad:
        raise ValueError(f"unknown plug name(s) {', '.join(repr(b) for b in bad)}; valid: {valid_names()}")
    return tuple(n for n in CONNECTORS if n in got)


def market_of(region: str | None) -> str | None:
    """The charging market of a region key (``us``, ``us-core``, ``fr``, ``jp``, ``jp-mlit``), a country code
    (``DE``) or a market name (:data:`MARKETS`); None for an ``osm:`` extract or no region (no market rule).

    Raises
    ------
    ValueError
        for a name that is none of these.
    """
    if region is None or str(region).startswith("osm:"):
        return None
    r = str(region).strip().casefold()
    if r in MARKETS:
        return r
    hit = REGION_MARKETS.get(r) or REGION_MARKETS.get(r.split("-")[0])
    if hit is None:
        raise ValueError(f"unknown region {region!r} for the plug rules: give a region key (us, us-core, fr, jp, "
                         f"jp-mlit, osm:PATH), a country code ({', '.join(sorted(REGION_MARKETS))}) or a market "
                         f"({', '.join(MARKETS)})")
    return hit


_MARKET_MAP: dict[str, dict[str, tuple[str, ...]]] = {
    NORTH_AMERICA: {CCS2: (CCS1,), TYPE2: (TYPE1,)},
    EUROPE: {CCS1: (CCS2,), TYPE1: (TYPE2,), NACS: (CCS2, TYPE2)},
    JAPAN: {CCS1: (CHADEMO,), CCS2: (CHADEMO,), TYPE2: (TYPE1,)},
}


def market_version(connectors, market: str | None) -> tuple[str, ...]:
    """The plugs of the same car as sold in ``market`` (the market rule of the module docstring); ``connectors``
    unchanged for no market."""
    if market is None:
        return tuple(n for n in CONNECTORS if n in connectors)
    table = _MARKET_MAP[market]
    out = {m for n in connectors for m in table.get(n, (n,))}
    return tuple(n for n in CONNECTORS if n in out)


def vehicle_make(vehicle, make: str | None = None) -> str | None:
    """``make``, else a catalogue entry's make, else the one of :data:`NACS_ADAPTER_MAKES` or ``Tesla`` that starts
    the vehicle's name (``"Hyundai Ioniq 5 ..."``); None when none does."""
    if make:
        return make
    if getattr(vehicle, "make", None):
        return vehicle.make
    vp = getattr(vehicle, "vehicle", vehicle)
    name = _word(getattr(vp, "name", "") or "")
    for m in sorted((*NACS_ADAPTER_MAKES, "Tesla", "Mercedes"), key=len, reverse=True):
        if name.startswith(_word(m)):
            return "Mercedes-Benz" if m == "Mercedes" else m
    return None


def accepted_connectors(vehicle, region: str | None, adapters: bool = False, make: str | None = None
                        ) -> tuple[str, ...]:
    """The plugs a plan in ``region`` may use with ``vehicle`` (:class:`VehicleParams` or a catalogue entry), in
    :data:`CONNECTORS` order: every plug when the vehicle's are unknown (empty), else the market rule
    (:func:`market_version` for :func:`market_of` ``region``) and, with ``adapters`` in North America, the NACS
    adapter rule for the CCS1 cars of :data:`NACS_ADAPTER_MAKES` (the make from ``make``, the entry or the name:
    :func:`vehicle_make`).

    Raises
    ------
    ValueError
        for an unknown region (:func:`market_of`).
    """
    vp = getattr(vehicle, "vehicle", vehicle)
    own = tuple(getattr(vp, "connectors", ()) or ())
    market = market_of(region)
    if not own:
        return CONNECTORS
    out = set(market_version(own, market))
    if adapters and market == NORTH_AMERICA and CCS1 in out and vehicle_make(vehicle, make) in NACS_ADAPTER_MAKES:
        out.add(NACS)
    return tuple(n for n in CONNECTORS if n in out)


# ---------------------------------------------------------------------------- the library's rule
CP_DC_PORTS = {"ccs": CCS1, "chademo": CHADEMO}
"""chargeprice DC plug families -> the North American plug (the library's cars are EPA-tested North American
cars); ``tesla_suc`` / ``tesla_ccs`` (Superchargers, with or without adapters) are not read: a Tesla takes the
Tesla rule"""


def library_connectors(make: str, model: str, cp_id: str | None = None, cp_dc_ports=()) -> tuple[tuple[str, ...],
                                                                                                  list[dict]]:
    """The plugs of a library car (a North American car of model year 2015-2024) and the ``sources`` entries
    saying where they come from: a Tesla: NACS (DC and AC, the rule); else the DC plug from chargeprice's
    ``dc_charger.ports`` of the joined record (``ccs`` -> CCS1, ``chademo`` -> CHAdeMO) when it has one, else
    the rule (CHAdeMO for :data:`CHADEMO_MODELS`, CCS1 otherwise); AC: Type 1 (SAE J1772) by the rule."""
    if make == "Tesla":
        return (NACS,), [{"rule": "connectors: Tesla, North America", "fields": ["connectors"],
                          "key": "NACS (SAE J3400, the Tesla connector) for DC and AC on every North American "
                                 "Tesla; chargeprice's ports (the European car, adapters) not used"}]
    sources = []
    dc = sorted({CP_DC_PORTS[p] for p in cp_dc_ports if p in CP_DC_PORTS}, key=CONNECTORS.index)
    if dc:
        sources.append({"source": CP_SOURCE, "file": CP_FILE,
                        "row": cp_id, "key": f"dc_charger.ports {list(cp_dc_ports)}",
                        "fields": ["connectors (DC plug family, North American version: ccs -> CCS1)"]})
    else:
        dc = [CHADEMO if (make, model) in CHADEMO_MODELS else CCS1]
        sources.append({"rule": "connectors: DC, North America", "fields": ["connectors (DC)"],
                        "key": f"no DC ports in the data: {dc[0]} by the rule ("
                               + ("a CHAdeMO model" if dc[0] == CHADEMO else "a North American car of MY 2015-2024")
                               + ")"})
    sources.append({"rule": "connectors: AC, North America", "fields": ["connectors (AC)"],
                    "key": "Type 1 (SAE J1772), the North American AC inlet"})
    return tuple(n for n in CONNECTORS if n in (*dc, TYPE1)), sources
