"""Charger files any user can bring (``--chargers FILE``), for any region: VEGA's own schema (CSV or JSON) and
two public exports, the US DOE AFDC station CSV and Open Charge Map's POI JSON.

:func:`read_columns` detects the format (:func:`detect_format`: the extension, then the CSV header or the JSON
fields) and returns the fields of a :class:`~vega_core.data.chargers.ChargerSites`
(:func:`vega_core.data.chargers.read_charger_file` makes it one: ``network``, ``connectors`` and ``station_id``
filled like :func:`~vega_core.data.chargers.irve_to_sites` does; this module sits below ``chargers``, which
imports it), whose ``info["file"]`` holds
the format, the file's sha256 and ``counts``: every row is either a site (``sites``) or skipped for one reason
(``skipped_*``, the first rule it fails), so ``rows = sites + sum(skipped_*)``; values repaired or set to
unknown on kept sites are counted apart (``fixed_*``, ``kw_unknown``, ``stalls_unknown``). No row is dropped
silently, and bad input never raises anything but ``ValueError`` with a message: a missing required column
(naming the columns and the schema), an empty file, an unknown format, or a file whose every row is skipped.

Formats (:data:`FORMATS`):

``vega``
    CSV with a header (separated by ``,``, ``;`` or tabs: the header's most frequent one), or JSON (a list of objects, or ``{"sites": [...]}``; the 2026 Supercharger lists of
    the mirror are of this kind). Fields (names case-insensitive): ``lat``, ``lon`` (degrees, required;
    aliases ``latitude``, ``longitude``, ``lng``), ``name``, ``network``, ``kw`` (the site's peak DC power,
    kW), ``stalls``, ``connectors`` (a JSON list, or one string separated by ``;`` or ``,``, of plug names:
    :data:`PLUG_WORDS`), ``id``, ``country`` (ISO alpha-2, alias ``cc``). Other columns are ignored (listed
    in ``info["file"]["columns_ignored"]``). Every row with usable coordinates is a site.
``afdc``
    The US DOE Alternative Fuels Data Center station export (``alt_fuel_stations*.csv``). Required columns
    :data:`AFDC_REQUIRED`; a row is a site when ``Fuel Type Code`` is ``ELEC``, ``Status Code`` is ``E``
    (available), ``Access Code`` is not ``private`` and ``EV DC Fast Count`` > 0 (its ``stalls``). The classic
    export has no per-site DC power: a column whose name says DC power (:data:`AFDC_KW_COLUMN`) gives ``kw``
    when present, else ``kw`` is 0 (unknown: the planner charges at
    :data:`vega_core.energy.charging.DEFAULT_SITE_KW`, ``--min-kw`` leaves the site out) and counted
    ``kw_unknown``. ``EV Connector Types`` (space-separated): :data:`AFDC_PLUGS`.
``ocm``
    Open Charge Map's ``/poi`` JSON (a list of POIs with ``AddressInfo``, ``OperatorInfo``, ``Connections``,
    ``StatusType``). A POI is a site when it is not marked non-operational (``StatusType.IsOperational``)
    and has a DC connection (:func:`_ocm_is_dc`: ``CurrentTypeID`` 30, or a DC-only plug CCS/CHAdeMO/Tesla
    Supercharger, or ``PowerKW`` >= :data:`~vega_core.data.irve.DC_MIN_KW`; an explicit AC current type
    ``10``/``20`` keeps a Tesla (Model S/X) connection, a destination charger, AC). ``kw`` = the highest DC
    ``PowerKW``, ``stalls`` = the sum of the DC connections' ``Quantity`` (1 when missing), ``connectors`` =
    the plugs of all its connections (:data:`OCM_TYPE_PLUGS` by ``ConnectionTypeID``, else the
    ``ConnectionType.Title`` words).

Shared rules (:data:`RULES`, part of the graph cache key): coordinates must be finite numbers in range and
not (0, 0) (``skipped_bad_coords``); a non-empty ``id`` seen before skips the row (``skipped_duplicate_id``);
``kw`` above :data:`~vega_core.data.irve.MAX_KW` is taken as W when the result lies in [``MIN_KW``,
``MAX_KW``] (``fixed_w_as_kw``, the IRVE reader's unit rule), any other value that is no number, NaN, <= 0,
below ``MIN_KW`` or still above ``MAX_KW`` leaves the site kept as of unknown power (``fixed_kw_invalid``);
a stall count that is no non-negative whole number is set unknown (``fixed_stalls_invalid``). A missing name
becomes the id or the coordinates (``fixed_name_missing``); networks are normalised by
:func:`~vega_core.data.irve.network_name` (``"TESLA"``, ``"Tesla Motors (Worldwide)"`` -> ``Tesla``).

Plugs map onto the bits of :mod:`vega_core.data.irve` (``CCS2``, ``CHADEMO``, ``TYPE2``, ``TYPE_EF``,
``OTHER``, ``NACS``). CCS1 has no socket bit (:mod:`vega_core.planners.charger_filter`: "CCS1 and the AC plugs
match no socket bit"), so a CCS1 car under ``--connectors`` fits only sites of unknown sockets: a site naming
CCS1 (or a bare ``CCS``, which may be either) therefore records its sockets as unknown (0, it fits every car)
instead of the other plugs it names, which would exclude the CCS1 cars that charge there
(``fixed_connectors_unknown_ccs1``). Type 1 (J1772, AC) has no bit either and is left out of the mask. Plug
names of no known plug are ignored and counted (``connector_names_unknown``; the names in
``info["file"]["unknown_connectors"]``).

Charger files are never filtered by country: every site is offered to the region's attach rule
(:mod:`vega_core.graph.stations`, within ``ATTACH_MAX_KM`` of a road; ``osm:`` extracts first keep the sites
in their box), and the graph meta (``charger_file``) says how many were read and how many attached.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from collections import Counter
from pathlib import Path

import numpy as np

from vega_core.data import irve
from vega_core.data.files import sha256_file

#: the readers, by format name
FORMATS = ("vega", "afdc", "ocm")
#: prefix of the source key of a charger file (``file:/abs/path.csv``, :func:`file_key`)
FILE_PREFIX = "file:"
#: extensions that make a ``--chargers`` value a file path (after an optional ``.gz``)
FILE_SUFFIXES = (".csv", ".json", ".gz")

#: a plug that is DC but has no socket bit (CCS1; a bare CCS may be CCS1): the site's sockets become unknown
_NO_BIT_DC = -1

#: plug words (lower case, everything but letters and digits dropped) -> socket bit (0: an AC plug with no
#: bit, Type 1; ``_NO_BIT_DC``: CCS1 / a bare CCS). The words of :data:`vega_core.vehicles.connectors.ALIASES`
#: and the IRVE socket kinds; the data layer cannot import the vehicles layer, so the site words live here.
PLUG_WORDS: dict[str, int] = {
    **dict.fromkeys(("ccs2", "combo2", "ccscombo2", "ccstype2", "type2combo", "ccseu"), irve.CCS2),
    **dict.fromkeys(("ccs1", "combo1", "ccscombo1", "ccstype1", "j1772combo", "saecombo", "ccs", "combo",
                     "ccscombo"), _NO_BIT_DC),
    **dict.fromkeys(("chademo",), irve.CHADEMO),
    **dict.fromkeys(("nacs", "tesla", "j3400", "saej3400", "teslasupercharger", "supercharger"), irve.NACS),
    **dict.fromkeys(("type2", "type2ac", "mennekes", "iec621962", "t2", "type2socket", "type2tethered"),
                    irve.TYPE2),
    **dict.fromkeys(("type1", "type1ac", "j1772", "saej1772", "t1"), 0),
    **dict.fromkeys(("ef", "typeef", "typee", "typef", "schuko", "domestic", "cee74"), irve.TYPE_EF),
    **dict.fromkeys(("other", "gbt", "type3", "type3a", "type3c", "nema515", "nema520", "nema1450"), irve.OTHER),
}

# --- VEGA schema ------------------------------------------------------------------------------------------
#: the VEGA schema's fields (required first), for messages and the docs
VEGA_FIELDS = ("lat", "lon", "name", "network", "kw", "stalls", "connectors", "id", "country")
VEGA_REQUIRED = ("lat", "lon")
#: accepted spellings of VEGA fields (lower case)
VEGA_ALIASES = {"latitude": "lat", "longitude": "lon", "lng": "lon", "cc": "country", "station_id": "id"}
SCHEMA_HELP = ("VEGA's charger schema: columns lat, lon (degrees, required), name, network, kw (site peak DC "
               "kW), stalls, connectors ('CCS2;CHAdeMO'), id, country, as CSV with a header or JSON (a list of "
               "objects or {\"sites\": [...]}); also read: the US DOE AFDC station CSV (alt_fuel_stations*.csv) "
               "and Open Charge Map POI JSON (docs/chargers_irve.md, 'Your own charger file')")

# --- AFDC -------------------------------------------------------------------------------------------------
AFDC_REQUIRED = ("Latitude", "Longitude", "EV DC Fast Count")
#: AFDC columns used when present
AFDC_OPTIONAL = ("Fuel Type Code", "Status Code", "Station Name", "ID", "EV Network", "EV Connector Types",
                 "Access Code", "Country")
#: a header naming a DC power column (any case): ``EV DC Fast Power``, ``EV DC Power (kW)``, ...
AFDC_KW_COLUMN = re.compile(r"\bdc\b.*\b(power|kw)\b", re.IGNORECASE)
#: ``EV Connector Types`` words -> socket bit (as :data:`PLUG_WORDS`)
AFDC_PLUGS: dict[str, int] = {"J1772COMBO": _NO_BIT_DC, "CHADEMO": irve.CHADEMO, "TESLA": irve.NACS,
                              "NACS": irve.NACS, "J3400": irve.NACS, "J1772": 0, "NEMA515": irve.OTHER,
                              "NEMA520": irve.OTHER, "NEMA1450": irve.OTHER, "CCS2": irve.CCS2,
                              "TYPE2": irve.TYPE2}

# --- Open Charge Map --------------------------------------------------------------------------------------
#: ``ConnectionTypeID`` -> socket bit (Open Charge Map reference data: 33 CCS Type 2, 32 CCS Type 1, 2 CHAdeMO,
#: 27 Tesla Supercharger, 30 Tesla Model S/X, 25 Type 2 socket, 1036 Type 2 tethered, 1 Type 1 J1772); other
#: types go by the words of their title
OCM_TYPE_PLUGS: dict[int, int] = {33: irve.CCS2, 32: _NO_BIT_DC, 2: irve.CHADEMO, 27: irve.NACS, 30: irve.NACS,
                                  25: irve.TYPE2, 1036: irve.TYPE2, 1: 0}
#: connection types that are DC whatever the current says: CCS1, CCS2, CHAdeMO, Tesla Supercharger
OCM_DC_TYPES = frozenset({32, 33, 2, 27})
#: ``CurrentTypeID`` of DC, and of AC (single / three phase)
OCM_DC_CURRENT, OCM_AC_CURRENTS = 30, frozenset({10, 20})

#: everything the readers decide by (the graph cache key holds it: a rule change rebuilds)
RULES = {"version": 1, "kw": [irve.MIN_KW, irve.MAX_KW], "dc_kw": irve.DC_MIN_KW, "plugs": PLUG_WORDS,
         "afdc_plugs": AFDC_PLUGS, "ocm_plugs": OCM_TYPE_PLUGS, "ocm_dc_types": sorted(OCM_DC_TYPES),
         "aliases": irve.NETWORK_ALIASES, "ccs1": "unknown"}


# ------------------------------------------------------------------------------------------------ paths, keys
def looks_like_path(value) -> bool:
    """Whether a ``--chargers`` value names a file: it contains a path separator, ends with ``.csv``,
    ``.json`` or ``.gz``, starts with :data:`FILE_PREFIX`, or is an existing file."""
    s = str(value).strip()
    if not s:
        return False
    return (s.startswith(FILE_PREFIX) or "/" in s or os.sep in s or s.lower().endswith(FILE_SUFFIXES)
            or Path(s).expanduser().is_file())


def file_key(value) -> str:
    """The source key of a charger file (``file:`` + its absolute path).

    Raises
    ------
    ValueError
        when the file does not exist or is not a regular file.
    """
    s = str(value).strip()
    if s.startswith(FILE_PREFIX):
        s = s[len(FILE_PREFIX):]
    p = Path(s).expanduser()
    if not p.exists():
        raise ValueError(f"charger file {s!r} does not exist (--chargers takes a list name or the path of a CSV "
                         f"or JSON charger file; {SCHEMA_HELP})")
    if not p.is_file():
        raise ValueError(f"charger file {s!r} is not a regular file")
    return FILE_PREFIX + str(p.resolve())


def is_file_key(key) -> bool:
    """Whether a source key names a charger file (:func:`file_key`)."""
    return isinstance(key, str) and key.startswith(FILE_PREFIX)


def key_path(key: str) -> Path:
    """The path of a :func:`file_key`."""
    return Path(key[len(FILE_PREFIX):])


_SHA_MEMO: dict[tuple[str, int, int], str] = {}


def file_sha256(path: str | Path) -> str:
    """sha256 of a charger file, memoised on (path, size, mtime): a graph lookup per trip does not re-hash."""
    p = Path(path)
    st = p.stat()
    k = (str(p), st.st_size, st.st_mtime_ns)
    if k not in _SHA_MEMO:
        _SHA_MEMO[k] = sha256_file(p)
    return _SHA_MEMO[k]


def file_identity(key: str) -> dict:
    """Cache-key part of a charger file: its path, sha256 and the readers' :data:`RULES`."""
    p = key_path(key)
    return {"file": str(p), "sha256": file_sha256(p), "rules": RULES}


# ------------------------------------------------------------------------------------------------ row rules
def _word(text) -> str:
    return re.sub(r"[^0-9a-z]+", "", str(text).casefold())


def _number(x) -> float:
    """A number from a JSON value or CSV cell (``"150"``, ``"150 kW"``, ``"7,4"``); NaN when it is none."""
    if isinstance(x, bool) or x is None:
        return math.nan
    if isinstance(x, (int, float)):
        return float(x)
    s = str(x).strip().lower().removesuffix("kw").strip().replace(",", ".")
    try:
        return float(s)
    except ValueError:
        return math.nan


def _blank(x) -> bool:
    return x is None or (isinstance(x, str) and not x.strip())


class _Sites:
    """Accumulates kept sites and the counts of one file."""

    def __init__(self):
        self.rows: list[tuple] = []
        self.counts: Counter = Counter()
        self.ids: set[str] = set()
        self.unknown_plugs: Counter = Counter()

    def coords(self, lat, lon) -> tuple[float, float] | None:
        """Checked (lat, lon), or None (counted ``skipped_bad_coords``)."""
        la, lo = _number(lat), _number(lon)
        if (not (math.isfinite(la) and math.isfinite(lo)) or abs(la) > 90.0 or abs(lo) > 180.0
                or (la == 0.0 and lo == 0.0)):
            self.counts["skipped_bad_coords"] += 1
            return None
        return la, lo

    def duplicate(self, sid: str) -> bool:
        """Whether a non-empty id was seen before (counted ``skipped_duplicate_id``); records it otherwise."""
        if not sid:
            return False
        if sid in self.ids:
            self.counts["skipped_duplicate_id"] += 1
            return True
        self.ids.add(sid)
        return False

    def kw(self, value) -> float:
        """Site kW after the unit rule; 0 when unknown (``kw_unknown``) or invalid (``fixed_kw_invalid``)."""
        if _blank(value):
            self.counts["kw_unknown"] += 1
            return 0.0
        k = _number(value)
        if math.isfinite(k) and k > irve.MAX_KW and irve.MIN_KW <= k / 1000.0 <= irve.MAX_KW:
            self.counts["fixed_w_as_kw"] += 1
            return k / 1000.0
        if not (math.isfinite(k) and irve.MIN_KW <= k <= irve.MAX_KW):
            self.counts["fixed_kw_invalid"] += 1
            return 0.0
        return k

    def stalls(self, value) -> int:
        """Stall count; 0 when unknown (``stalls_unknown``) or invalid (``fixed_stalls_invalid``)."""
        if _blank(value):
            self.counts["stalls_unknown"] += 1
            return 0
        n = _number(value)
        if not (math.isfinite(n) and n >= 0 and n == int(n)):
            self.counts["fixed_stalls_invalid"] += 1
            return 0
        return int(n)

    def plugs(self, bits: list[int | None], words: list[str]) -> int:
        """The socket bitmask of a site's plug bits (None: an unknown name, ``words`` alongside)."""
        for b, w in zip(bits, words, strict=True):
            if b is None:
                self.counts["connector_names_unknown"] += 1
                self.unknown_plugs[w] += 1
        if _NO_BIT_DC in bits:
            self.counts["fixed_connectors_unknown_ccs1"] += 1
            return 0
        m = 0
        for b in bits:
            m |= b or 0
        return m

    def add(self, name: str, lat: float, lon: float, stalls: int, kw: float, country: str, network: str,
            conn: int, sid: str) -> None:
        name = " ".join(str(name or "").split())
        if not name:
            self.counts["fixed_name_missing"] += 1
            name = sid or f"{lat:.5f}, {lon:.5f}"
        self.rows.append((name, lat, lon, stalls, kw, country, network, conn, sid))

    def finish(self, path: Path, fmt: str, n_rows: int, extra: dict | None = None) -> dict:
        r = self.rows
        counts = {"rows": n_rows, "sites": len(r),
                  **{k: int(v) for k, v in sorted(self.counts.items()) if k.startswith("skipped_")},
                  **{k: int(v) for k, v in sorted(self.counts.items()) if not k.startswith("skipped_")}}
        skipped = sum(v for k, v in counts.items() if k.startswith("skipped_"))
        if skipped + len(r) != n_rows:  # every row is a site or skipped for one reason
            raise RuntimeError(f"{path}: charger file counts do not add up ({counts})")
        if not r:
            what = ", ".join(f"{k} {v}" for k, v in counts.items() if k.startswith("skipped_")) or "no rows"
            raise ValueError(f"charger file {path} ({fmt} format) has no usable site: {n_rows} rows, {what}")
        info = {"format": fmt, "path": str(path), "name": path.name, "sha256": file_sha256(path),
                "counts": counts, **(extra or {})}
        if self.unknown_plugs:
            info["unknown_connectors"] = dict(self.unknown_plugs.most_common(20))
        return {"name": [x[0] for x in r],
                "lat_deg": np.array([x[1] for x in r], np.float64), "lon_deg": np.array([x[2] for x in r], np.float64),
                "stalls": np.array([x[3] for x in r], np.int32), "kw": np.array([x[4] for x in r], np.float32),
                "country": [x[5] for x in r], "network": [x[6] for x in r],
                "connectors": np.array([x[7] for x in r], np.int32), "station_id": [x[8] for x in r],
                "info": {"file": info}}


def _network(raw, station_name: str = "") -> str:
    raw = " ".join(str(raw or "").split())
    if not raw or "unknown operator" in raw.casefold():
        return ""
    return irve.network_name(raw, "", station_name)


# ------------------------------------------------------------------------------------------------ VEGA schema
def _split_plugs(value) -> list[str]:
    if _blank(value):
        return []
    parts = value if isinstance(value, (list, tuple)) else re.split(r"[;,|]", str(value))
    return [str(p).strip() for p in parts if str(p).strip()]


def _vega_row(acc: _Sites, rec: dict) -> None:
    """One record (field -> value, names already canonical) of the VEGA schema."""
    xy = acc.coords(rec.get("lat"), rec.get("lon"))
    if xy is None:
        return
    sid = "" if _blank(rec.get("id")) else str(rec.get("id")).strip()
    if acc.duplicate(sid):
        return
    words = _split_plugs(rec.get("connectors"))
    name = "" if _blank(rec.get("name")) else str(rec["name"])
    acc.add(name, *xy, acc.stalls(rec.get("stalls")), acc.kw(rec.get("kw")),
            str(rec.get("country") or "").strip().upper(), _network(rec.get("network"), name),
            acc.plugs([PLUG_WORDS.get(_word(w)) for w in words], words), sid)


def _canonical(name: str) -> str:
    k = str(name).strip().lower()
    return VEGA_ALIASES.get(k, k)


def _missing_vega(names) -> list[str]:
    have = {_canonical(n) for n in names}
    return [c for c in VEGA_REQUIRED if c not in have]


def _read_vega_records(path: Path, records, fields_seen: set[str]) -> dict:
    acc = _Sites()
    ignored = sorted({f for f in fields_seen if _canonical(f) not in VEGA_FIELDS})
    n = 0
    for rec in records:
        n += 1
        if not isinstance(rec, dict):
            acc.counts["skipped_not_an_object"] += 1
            continue
        _vega_row(acc, {_canonical(k): v for k, v in rec.items()})
    return acc.finish(path, "vega", n, {"columns_ignored": ignored} if ignored else None)


# ------------------------------------------------------------------------------------------------ AFDC
def _read_afdc(path: Path, header: list[str], rows) -> dict:
    col = {h.strip(): k for k, h in enumerate(header)}
    missing = [c for c in AFDC_REQUIRED if c not in col]
    if missing:
        raise ValueError(f"charger file {path}: an AFDC station export lacks the columns {missing} (required: "
                         f"{', '.join(AFDC_REQUIRED)}; used when present: {', '.join(AFDC_OPTIONAL)})")
    kw_col = next((h for h in col if AFDC_KW_COLUMN.search(h) and "count" not in h.lower()), None)
    absent = [c for c in AFDC_OPTIONAL if c not in col]
    acc = _Sites()
    n = 0

    def cell(row, name):
        k = col.get(name)
        return row[k].strip() if k is not None and k < len(row) else ""

    for row in rows:
        if not any(c.strip() for c in row):
            continue  # a blank line is no row
        n += 1
        fuel = cell(row, "Fuel Type Code")
        if "Fuel Type Code" in col and fuel.upper() != "ELEC":
            acc.counts["skipped_not_electric"] += 1
            continue
        xy = acc.coords(cell(row, "Latitude"), cell(row, "Longitude"))
        if xy is None:
            continue
        if "Status Code" in col and cell(row, "Status Code").upper() != "E":
            acc.counts["skipped_not_open"] += 1
            continue
        if cell(row, "Access Code").lower() == "private":
            acc.counts["skipped_private"] += 1
            continue
        dc = _number(cell(row, "EV DC Fast Count"))
        if not (math.isfinite(dc) and dc >= 1):
            acc.counts["skipped_not_dc"] += 1
            continue
        sid = cell(row, "ID")
        if acc.duplicate(f"afdc:{sid}" if sid else ""):
            continue
        words = cell(row, "EV Connector Types").upper().split()
        name = cell(row, "Station Name")
        acc.add(name, *xy, int(dc), acc.kw(cell(row, kw_col) if kw_col else ""),
                (cell(row, "Country") or "US").upper(), _network(cell(row, "EV Network"), name),
                acc.plugs([AFDC_PLUGS.get(w) for w in words], words), f"afdc:{sid}" if sid else "")
    extra = {"columns_absent": absent, "kw_column": kw_col}
    return acc.finish(path, "afdc", n, extra)


# ------------------------------------------------------------------------------------------------ Open Charge Map
#: the plug words matched inside an OCM connection title, longest first ("ccstype2" before "type2"); words of
#: two letters (``t1``, ``ef``) would match inside unrelated words
_TITLE_WORDS = sorted((w for w in PLUG_WORDS if len(w) > 2), key=len, reverse=True)


def _ocm_plug(c: dict) -> tuple[int | None, str]:
    """(socket bit or None, a word for messages) of one OCM connection."""
    tid = c.get("ConnectionTypeID")
    ctype = c.get("ConnectionType") if isinstance(c.get("ConnectionType"), dict) else {}
    if tid is None:
        tid = ctype.get("ID")
    if isinstance(tid, (int, float)) and not isinstance(tid, bool) and int(tid) in OCM_TYPE_PLUGS:
        return OCM_TYPE_PLUGS[int(tid)], str(tid)
    title = str(ctype.get("Title") or "")
    w = _word(title)
    for key in _TITLE_WORDS:
        if key in w:
            return PLUG_WORDS[key], title
    return None, title or f"ConnectionTypeID {tid}"


def _ocm_int(x) -> int | None:
    v = _number(x)
    return int(v) if math.isfinite(v) else None


def _ocm_is_dc(c: dict, bit: int | None) -> bool:
    """Whether an OCM connection is DC (module doc)."""
    cur = _ocm_int(c.get("CurrentTypeID"))
    if cur is None and isinstance(c.get("CurrentType"), dict):
        cur = _ocm_int(c["CurrentType"].get("ID"))
    tid = _ocm_int(c.get("ConnectionTypeID"))
    if cur == OCM_DC_CURRENT or tid in OCM_DC_TYPES or bit in (irve.CCS2, irve.CHADEMO, _NO_BIT_DC):
        return True
    if cur in OCM_AC_CURRENTS:
        return False
    k = _number(c.get("PowerKW"))
    return bit == irve.NACS or (math.isfinite(k) and k >= irve.DC_MIN_KW)


def _read_ocm(path: Path, pois: list) -> dict:
    acc = _Sites()
    n = 0
    for p in pois:
        n += 1
        if not isinstance(p, dict):
            acc.counts["skipped_not_an_object"] += 1
            continue
        addr = p.get("AddressInfo") if isinstance(p.get("AddressInfo"), dict) else {}
        xy = acc.coords(addr.get("Latitude"), addr.get("Longitude"))
        if xy is None:
            continue
        sid = "" if _blank(p.get("ID")) else f"ocm:{p['ID']}"
        if acc.duplicate(sid):
            continue
        status = p.get("StatusType") if isinstance(p.get("StatusType"), dict) else {}
        if status.get("IsOperational") is False:
            acc.counts["skipped_not_open"] += 1
            continue
        conns = [c for c in (p.get("Connections") or []) if isinstance(c, dict)]
        plugs = [_ocm_plug(c) for c in conns]
        dc = [c for c, (b, _) in zip(conns, plugs, strict=True) if _ocm_is_dc(c, b)]
        if not dc:
            acc.counts["skipped_not_dc"] += 1
            continue
        given = [c.get("PowerKW") for c in dc if not _blank(c.get("PowerKW"))]
        kw = max([acc.kw(v) for v in given]) if given else acc.kw("")  # invalid values: counted per connection
        q = [_ocm_int(c.get("Quantity")) for c in dc]
        stalls = sum(v if v is not None and v > 0 else 1 for v in q)
        op = p.get("OperatorInfo") if isinstance(p.get("OperatorInfo"), dict) else {}
        country = addr.get("Country") if isinstance(addr.get("Country"), dict) else {}
        title = str(addr.get("Title") or "")
        acc.add(title, *xy, stalls, kw, str(country.get("ISOCode") or "").upper(), _network(op.get("Title"), title),
                acc.plugs([b for b, _ in plugs], [w for _, w in plugs]), sid)
    return acc.finish(path, "ocm", n)


# ------------------------------------------------------------------------------------------------ detection
def _text(path: Path) -> str:
    try:
        with irve._open_text(path) as f:
            return f.read()
    except UnicodeDecodeError as exc:
        raise ValueError(f"charger file {path} is not UTF-8 text ({exc}); {SCHEMA_HELP}") from exc
    except (OSError, EOFError) as exc:
        raise ValueError(f"charger file {path} cannot be read ({exc})") from exc


def _kind(path: Path, text: str) -> str:
    """``"csv"`` or ``"json"``: the extension (``.gz`` stripped), else the first character."""
    name = path.name.lower().removesuffix(".gz")
    if name.endswith(".json") or name.endswith(".geojson"):
        return "json"
    if name.endswith(".csv"):
        return "csv"
    return "json" if text.lstrip()[:1] in ("[", "{") else "csv"


def detect_format(path: str | Path) -> str:
    """The format of a charger file (:data:`FORMATS`), by extension and header / fields; ``ValueError`` for an
    empty file or one of no known format."""
    p = Path(path)
    text = _text(p)
    return _parse(p, text)[0]


def _parse(path: Path, text: str):
    """(format, payload): for CSV (header, rows), for JSON the list of records and the fields seen."""
    if not text.strip():
        raise ValueError(f"charger file {path} is empty; expected {SCHEMA_HELP}")
    if _kind(path, text) == "json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"charger file {path} is not valid JSON ({exc}); {SCHEMA_HELP}") from exc
        if isinstance(data, dict) and isinstance(data.get("sites"), list):
            data = data["sites"]
        if not isinstance(data, list):
            keys = ", ".join(list(data)[:8]) if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"charger file {path}: unknown JSON layout ({keys}); expected {SCHEMA_HELP}")
        if not data:
            raise ValueError(f"charger file {path} has no sites (an empty list); expected {SCHEMA_HELP}")
        objs = [x for x in data if isinstance(x, dict)]
        if any("AddressInfo" in x for x in objs[:200]):
            return "ocm", data
        fields = {k for x in objs for k in x}
        missing = _missing_vega(fields)
        if missing:
            raise ValueError(f"charger file {path}: unknown format, its objects lack the fields {missing} "
                             f"(fields seen: {', '.join(sorted(fields)[:12]) or 'none'}); expected {SCHEMA_HELP}")
        return "vega", (data, fields)
    first = text.lstrip("\n").split("\n", 1)[0]
    delim = max((",", ";", "\t"), key=first.count)  # a spreadsheet's ';' or tab export reads too
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delim)
    header = next(reader, None) or []
    names = [h.strip() for h in header]
    if "EV DC Fast Count" in names or "Fuel Type Code" in names:
        return "afdc", (header, reader)
    missing = _missing_vega(names)
    if missing:
        raise ValueError(f"charger file {path}: unknown CSV format, missing the columns {missing} (header: "
                         f"{', '.join(names[:12]) or 'none'}); expected {SCHEMA_HELP}")
    return "vega", (header, reader)


def read_columns(path: str | Path) -> dict:
    """Read a charger file of any of :data:`FORMATS` (plain or gzip) into per-site columns (module doc for the
    rules); :func:`vega_core.data.chargers.read_charger_file` makes them a ``ChargerSites``.

    Returns
    -------
    dict
        The :class:`~vega_core.data.chargers.ChargerSites` fields of the kept sites (``name``, ``lat_deg``,
        ``lon_deg``, ``stalls``, ``kw``, ``country``, ``network``, ``connectors``, ``station_id``) and ``info``,
        whose ``info["file"]`` holds ``format``, ``path``, ``name``, ``sha256``, ``counts`` (``rows``,
        ``sites``, ``skipped_*``, ``fixed_*``, ``kw_unknown``, ...) and what the reader noticed
        (``columns_ignored``, ``columns_absent``, ``kw_column``, ``unknown_connectors``).

    Raises
    ------
    ValueError
        for a missing or unreadable file, an empty one, an unknown format, missing required columns, or a file
        whose every row is skipped.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"charger file {p} does not exist; expected {SCHEMA_HELP}")
    fmt, payload = _parse(p, _text(p))
    if fmt == "ocm":
        return _read_ocm(p, payload)
    if fmt == "afdc":
        return _read_afdc(p, *payload)
    first, second = payload
    if isinstance(second, set):  # JSON: the records and the fields seen
        return _read_vega_records(p, first, second)
    names = [h.strip() for h in first]  # CSV: the header and the row reader
    records = ({n: (row[k] if k < len(row) else "") for k, n in enumerate(names)}
               for row in second if any(c.strip() for c in row))
    return _read_vega_records(p, records, set(names))
