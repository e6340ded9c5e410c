"""Tesla Supercharger site lists: readers for the supercharge.info schemas, the per-region choice of list.

Readers return a :class:`ChargerSites` of *open* sites:

- ``allSites`` JSON (supercharge.info ``/service/supercharge/allSites``): ``status == "OPEN"``;
- the 2022-09 CSV export: it has no status column; a site counts as open when it has an ``Open Date``
  (sites without one are permits/construction in supercharge.info);
- the 2026 US JSON (``sites``: name, city, state, lat, lon, stalls, kw): all listed sites;
- the 2026 EU JSON (``sites`` with ``cc``): filtered upstream to ``status=OPEN``.

Country names are normalised to ISO-3166 alpha-2 codes (``US``, ``FR``, ``JP``, ...).

Besides the Tesla lists, France has every public DC charger of the national IRVE file (``irve-fr``,
:mod:`vega_core.data.irve`): ``--chargers irve`` (every IRVE DC site) and ``--chargers all`` (the IRVE sites and
the 2026 EU Supercharger list, each Supercharger once: :func:`merge_irve_tesla`). ``all`` is the default of ``fr``;
``--chargers tesla`` (or ``2026``) plans on the Superchargers alone.

Any region also takes a charger file the user brings (``--chargers FILE``: VEGA's own CSV/JSON schema, the US DOE
AFDC station export or Open Charge Map's POI JSON; :mod:`vega_core.data.charger_files`), resolved to the source
key ``file:/abs/path``.

Every site has a ``network`` (normalised operator name: ``"Tesla"`` for the Tesla lists, :func:`~vega_core.data.
irve.network_name` for IRVE sites), a ``connectors`` bitmask (the constants of :mod:`vega_core.data.irve`) and a
``station_id``. The Tesla lists name no plug, so their connectors follow one rule by country
(:data:`TESLA_CONNECTORS`, :func:`tesla_connectors`): NACS (Tesla's connector, SAE J3400) in the US, Canada,
Mexico, Puerto Rico and Japan; GB/T (the ``OTHER`` bit) in China; unknown (0) in South Korea and Taiwan (both
plugs in use) and where the country is missing; CCS2 everywhere else (Europe, Middle East, Oceania). The 2026 EU
list is filtered upstream to sites with CCS2 stalls (``ccs2>0``), so there the list itself says CCS2. Japanese
Superchargers have no CHAdeMO plug of their own (Tesla's cars there use an adapter): the rule never sets
``CHADEMO``. US sites with a CCS1 "Magic Dock" are not named by the lists (no CCS1 bit).

The 2022 CSV lost its non-ASCII characters upstream (``Choteauroux`` for ``Châteauroux``, ``Hamamatsu ??``
for ``Hamamatsu 浜松``). :func:`load_chargers` repairs such a name from the nearest site of the lists in
:data:`NAME_REFERENCES` within :data:`NAME_REPAIR_KM` whose proper name explains the damage (see
:func:`repair_names`); a ``?`` run left unexplained that stands as its own word is dropped. Names are never
made up: a name is either kept, taken verbatim from a reference site, or has its ``?`` words removed.
"""

from __future__ import annotations

import csv
import json
import re
import unicodedata
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from vega_core.data.irve import CCS2, NACS, OTHER, TESLA, TESLA_DEDUPE_RADIUS_M

#: the most recent Tesla Supercharger list covering each region (``--chargers tesla``): us/us-core the 2026-07-24 US
#: list (3,167 sites); fr the 2026-08-03 EU list filtered to FR (263 open sites); jp (and osm extracts, anywhere) the
#: 2022-09 CSV, the most recent list that covers Japan and the world
TESLA_CHARGERS: dict[str, str] = {
    "us": "sc-us-2026",
    "us-core": "sc-us-2026",
    "fr": "sc-eu-2026",
    "jp": "sc-csv-2022",
    "jp-mlit": "sc-csv-2022",
    "osm": "sc-csv-2022",  # all countries, sites inside the extract's bbox
}

#: the per-region default charger set (the choice made explicit): every fast charger the project has for the region.
#: fr: every DC site of the national IRVE file and the 2026 Superchargers, each once (``all``); elsewhere the Tesla
#: list of :data:`TESLA_CHARGERS` (no all-network source is mirrored for the US or Japan: bring one with
#: ``--chargers FILE``). Older vintages stay available by year (:func:`resolve_chargers`, ``--chargers 2022``).
DEFAULT_CHARGERS: dict[str, str] = {**TESLA_CHARGERS, "fr": "irve-fr+sc-eu-2026"}

#: charger list per network year and region (``"*"``: every region); a region missing from a year has no
#: list of that year (:func:`resolve_chargers` raises)
YEAR_CHARGERS: dict[str, dict[str, str]] = {
    "2021": {"*": "sc-allsites-2021"},
    "2022": {"*": "sc-csv-2022"},
    "2026": {"us": "sc-us-2026", "us-core": "sc-us-2026", "fr": "sc-eu-2026"},
}

#: per-region choices besides years and source keys: ``irve`` (every IRVE DC site) and ``all`` (IRVE + the 2026
#: Tesla list, deduplicated, :func:`merge_irve_tesla`); France only (the IRVE file is France's)
REGION_CHOICES: dict[str, dict[str, str]] = {
    "fr": {"irve": "irve-fr", "all": "irve-fr+sc-eu-2026"},
}

#: merged charger sets: key -> (IRVE source, Tesla list source), see :func:`merge_irve_tesla`
MERGED_CHARGERS: dict[str, tuple[str, str]] = {"irve-fr+sc-eu-2026": ("irve-fr", "sc-eu-2026")}

#: connectors of a Tesla list site by country (module doc); countries not listed: CCS2
TESLA_CONNECTORS: dict[str, int] = {"US": NACS, "CA": NACS, "MX": NACS, "PR": NACS, "JP": NACS, "CN": OTHER,
                                    "KR": 0, "TW": 0, "": 0}

#: why each default was chosen (stored in graph meta as ``charger_choice``)
CHOICE_NOTE = ("every fast charger mirrored for the region: fr irve-fr+sc-eu-2026 (every DC site of the IRVE file, "
               "2026-04-09, and the 2026-08-03 Superchargers, each once); elsewhere the most recent Tesla list "
               "covering the region: us/us-core sc-us-2026 (3,167 sites, 2026-07-24), jp/osm sc-csv-2022 (2022-09, JP 71 open; no later "
               "list covers Japan); the paper's 2,011 US sites are closest to sc-csv-2022 (1,791 open US): "
               "use --chargers 2022 for that vintage")

#: lists with proper UTF-8 names used to repair the damaged names of the 2022 CSV
NAME_REFERENCES: tuple[str, ...] = ("sc-allsites-2021", "sc-eu-2026")
#: a reference site farther than this from a CSV site is never used for its name (km)
NAME_REPAIR_KM = 0.3

#: snap threshold of :func:`snap_to_graph` (km). The region build no longer snaps: it gives every site its own
#: node (:mod:`vega_core.graph.stations`, threshold ``ATTACH_MAX_KM``)
SNAP_MAX_KM = 5.0

_COUNTRY = {"USA": "US", "United States": "US", "France": "FR", "Japan": "JP", "Canada": "CA", "Mexico": "MX",
            "Germany": "DE", "Belgium": "BE", "Netherlands": "NL", "Luxembourg": "LU", "Monaco": "MC",
            "Liechtenstein": "LI", "Andorra": "AD", "Finland": "FI", "Switzerland": "CH"}


@dataclass
class ChargerSites:
    """Open charger sites.

    Attributes
    ----------
    name : list[str]
        Site names, length C.
    lat_deg, lon_deg : (C,) float64
        Site coordinates, degrees.
    stalls : (C,) int32
        Stall count (0 when unknown).
    kw : (C,) float32
        Peak power per stall, kW (0 when unknown).
    country : list[str]
        ISO alpha-2 country code per site ('' when unknown).
    name_fix : (C,) int8, optional
        What :func:`repair_names` did to each name: 0 kept, 1 repaired from a reference site,
        2 ``?`` words dropped (None: names not checked).
    network : list[str], optional
        Normalised network (operator) of each site: ``"Tesla"`` for the Tesla lists, the IRVE network
        (:func:`vega_core.data.irve.network_name`) otherwise (None: unknown; ``''`` for one unknown site).
    connectors : (C,) int32, optional
        Connector bitmask per site (:data:`vega_core.data.irve.CCS2`, ``CHADEMO``, ``TYPE2``, ``TYPE_EF``,
        ``OTHER``, ``NACS``; 0: unknown). Tesla lists: :func:`tesla_connectors`.
    station_id : list[str], optional
        Site identifier: the IRVE ``id_station_itinerance``, the list's own id (``supercharge.info:<id>``) or
        ``''``.
    info : dict
        What the reader did (IRVE: ``counts`` and ``snapshot``; :func:`merge_irve_tesla`: ``merge``).
    kw_ccs, kw_chademo : (C,) float32, optional
        Peak power of the site's CCS / CHAdeMO points, kW (IRVE sites: :attr:`vega_core.data.irve.IrveSites.
        kw_ccs`); 0: no such point or unknown, the site's ``kw`` applies (the Tesla lists' sites). None: the
        list gives no power per plug.
    """

    name: list[str]
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    stalls: np.ndarray
    kw: np.ndarray
    country: list[str]
    name_fix: np.ndarray | None = None
    network: list[str] | None = None
    connectors: np.ndarray | None = None
    station_id: list[str] | None = None
    info: dict = field(default_factory=dict)
    kw_ccs: np.ndarray | None = None
    kw_chademo: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.name)

    def select(self, mask: np.ndarray) -> ChargerSites:
        idx = np.flatnonzero(mask) if np.asarray(mask).dtype == bool else np.asarray(mask, dtype=np.int64)
        return ChargerSites([self.name[i] for i in idx], self.lat_deg[idx], self.lon_deg[idx], self.stalls[idx],
                            self.kw[idx], [self.country[i] for i in idx],
                            None if self.name_fix is None else self.name_fix[idx],
                            None if self.network is None else [self.network[i] for i in idx],
                            None if self.connectors is None else self.connectors[idx],
                            None if self.station_id is None else [self.station_id[i] for i in idx],
                            dict(self.info), None if self.kw_ccs is None else self.kw_ccs[idx],
                            None if self.kw_chademo is None else self.kw_chademo[idx])

    def per_network(self) -> dict[str, int]:
        """Network -> number of sites, largest first (ties by name; ``''`` for unknown)."""
        out: dict[str, int] = {}
        for n in (self.network if self.network is not None else [""] * len(self)):
            out[n] = out.get(n, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))

    def in_country(self, *codes: str) -> ChargerSites:
        return self.select(np.array([c in codes for c in self.country], dtype=bool))


def _num(x, default=0.0) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return default


def tesla_connectors(country: str) -> int:
    """Connector bitmask of a Tesla list site in ``country`` (ISO alpha-2): :data:`TESLA_CONNECTORS`, CCS2
    for a country not in it (module doc)."""
    return TESLA_CONNECTORS.get(country, CCS2)


def _make(rows: list[tuple], ids: bool = False) -> ChargerSites:
    """Tesla list rows ``(name, lat, lon, stalls, kw, country[, id])`` -> sites of network Tesla."""
    rows = [r for r in rows if np.isfinite(r[1]) and np.isfinite(r[2]) and abs(r[1]) <= 90 and abs(r[2]) <= 180]
    country = [r[5] for r in rows]
    return ChargerSites(
        name=[r[0] for r in rows],
        lat_deg=np.array([r[1] for r in rows], dtype=np.float64),
        lon_deg=np.array([r[2] for r in rows], dtype=np.float64),
        stalls=np.array([int(r[3]) for r in rows], dtype=np.int32),
        kw=np.array([r[4] for r in rows], dtype=np.float32),
        country=country,
        network=[TESLA] * len(rows),
        connectors=np.array([tesla_connectors(c) for c in country], dtype=np.int32),
        station_id=[f"supercharge.info:{r[6]}" if ids and r[6] not in (None, "") else "" for r in rows],
    )


def read_allsites_json(path: str | Path, open_only: bool = True) -> ChargerSites:
    """supercharge.info ``allSites`` JSON (list of sites with ``status``, ``gps``, ``address.country``).

    ``open_only=False`` keeps every status (permits, construction, closed): used as a name reference.
    """
    data = _load_json(path)
    if not isinstance(data, list):
        raise ValueError(f"{path}: expected the supercharge.info allSites schema (a JSON list of sites)")
    rows = []
    for s in data:
        if open_only and s.get("status") != "OPEN":
            continue
        gps = s.get("gps") or {}
        country = (s.get("address") or {}).get("country", "")
        rows.append((str(s.get("name", "")), _num(gps.get("latitude"), np.nan), _num(gps.get("longitude"), np.nan),
                     _num(s.get("stallCount")), _num(s.get("powerKilowatt")), _COUNTRY.get(country, country),
                     s.get("id")))
    return _make(rows, ids=True)


def read_csv_2022(path: str | Path) -> ChargerSites:
    """The 2022-09 CSV export (``Supercharger, ..., Country, Stalls, kW, GPS "lat, lon", ..., Open Date``)."""
    rows = []
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            reader = csv.DictReader(f)
            need = {"Supercharger", "Country", "Stalls", "kW", "GPS", "Open Date"}
            if not need <= set(reader.fieldnames or []):
                raise ValueError(f"{path}: missing CSV columns {sorted(need - set(reader.fieldnames or []))}")
            for r in reader:
                if not (r.get("Open Date") or "").strip():
                    continue
                try:
                    lat, lon = (float(v) for v in r["GPS"].split(","))
                except ValueError:
                    continue
                rows.append((r["Supercharger"], lat, lon, _num(r["Stalls"]), _num(r["kW"]),
                             _COUNTRY.get(r["Country"], r["Country"])))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 CSV ({exc})") from exc
    return _make(rows)


def read_sites_json(path: str | Path) -> ChargerSites:
    """The 2026 US/EU extracts: ``{"sites": [{name, lat, lon, stalls, kw, (cc | state)}]}``."""
    data = _load_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("sites"), list):
        raise ValueError(f"{path}: expected a JSON object with a 'sites' list")
    rows = []
    for s in data["sites"]:
        cc = s.get("cc") or ("US" if "state" in s else "")
        rows.append((str(s.get("name", "")), _num(s.get("lat"), np.nan), _num(s.get("lon"), np.nan),
                     _num(s.get("stalls")), _num(s.get("kw")), cc, s.get("id")))
    return _make(rows, ids=True)


def _load_json(path: str | Path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"charger file {path} is not valid JSON ({exc}); delete it and fetch it again") from exc


def irve_to_sites(irve) -> ChargerSites:
    """:class:`~vega_core.data.irve.IrveSites` -> :class:`ChargerSites` (country FR; ``info``: the reader's
    ``counts`` and ``snapshot``)."""
    n = len(irve)
    return ChargerSites(list(irve.name), irve.lat_deg.astype(np.float64), irve.lon_deg.astype(np.float64),
                        irve.stalls.astype(np.int32), irve.kw.astype(np.float32), ["FR"] * n, None,
                        list(irve.network), irve.connectors.astype(np.int32), list(irve.station_id),
                        {"counts": dict(irve.counts), "snapshot": {k: v for k, v in irve.snapshot.items()
                                                                   if k != "path"}},
                        irve.kw_ccs.astype(np.float32), irve.kw_chademo.astype(np.float32))


def read_irve_sites(path: str | Path) -> ChargerSites:
    """Every DC site of an IRVE static file (:func:`vega_core.data.irve.read_irve`) as :class:`ChargerSites`."""
    from vega_core.data.irve import read_irve

    return irve_to_sites(read_irve(path))


def read_charger_file(path: str | Path) -> ChargerSites:
    """A charger file the user brings (VEGA's CSV/JSON schema, an AFDC station CSV or Open Charge Map POI JSON,
    detected by itself) as :class:`ChargerSites`; ``info["file"]``: the format, sha256 and the reader's counts
    (:func:`vega_core.data.charger_files.read_columns`, every rule). Raises ``ValueError`` for bad input."""
    from vega_core.data.charger_files import read_columns

    return ChargerSites(**read_columns(path))


#: charger source key -> reader
READERS = {
    "sc-allsites-2021": read_allsites_json,
    "sc-csv-2022": read_csv_2022,
    "sc-us-2026": read_sites_json,
    "sc-eu-2026": read_sites_json,
    "irve-fr": read_irve_sites,
}


def merge_irve_tesla(irve, tesla: ChargerSites, radius_m: float = TESLA_DEDUPE_RADIUS_M) -> ChargerSites:
    """The IRVE DC sites and a Tesla list, each Supercharger once (``--chargers all``).

    An IRVE site of network Tesla within ``radius_m`` of a Tesla list site
    (:func:`vega_core.data.irve.dedupe_against`, ``candidates=is_tesla``: another network's charger next to a
    Supercharger is never dropped) is the same Supercharger: it is dropped and the list's record is kept, with
    from the nearest such IRVE site its stall count and power where the list has none (0), its connectors
    added (bitwise or) and its IRVE ``id_station_itinerance`` as ``station_id``. IRVE Tesla sites farther from
    every list site stay (sites the list lacks). Order: the Tesla list, then the remaining IRVE sites (file
    order). ``info["merge"]`` counts what was done; ``info["counts"]`` / ``["snapshot"]`` are the IRVE
    reader's. ``kw_ccs`` / ``kw_chademo``: the IRVE sites' own, 0 for the list's sites (their ``kw`` applies to
    every plug).
    """
    from scipy.spatial import cKDTree

    from vega_core.data.irve import dedupe_against
    from vega_core.geo import unit_xyz

    dup = dedupe_against(irve, tesla.lat_deg, tesla.lon_deg, radius_m, candidates=irve.is_tesla)
    t = tesla.select(np.ones(len(tesla), bool))
    stalls, kw = t.stalls.copy(), t.kw.copy()
    conn = (t.connectors if t.connectors is not None else np.zeros(len(t), np.int32)).copy()
    sid = list(t.station_id) if t.station_id is not None else [""] * len(t)
    filled_stalls = filled_kw = 0
    matched = np.zeros(len(t), bool)
    d_idx = np.flatnonzero(dup)
    if d_idx.size:
        dist, j = cKDTree(unit_xyz(t.lat_deg, t.lon_deg)).query(unit_xyz(irve.lat_deg[d_idx], irve.lon_deg[d_idx]))
        for k in np.argsort(-dist, kind="stable"):  # nearest last: it wins where several match one list site
            i, jj = int(d_idx[k]), int(j[k])
            matched[jj] = True
            conn[jj] |= int(irve.connectors[i])
            sid[jj] = irve.station_id[i]
            if tesla.stalls[jj] <= 0 and irve.stalls[i] > 0:
                stalls[jj] = irve.stalls[i]
            if not tesla.kw[jj] > 0 and irve.kw[i] > 0:
                kw[jj] = irve.kw[i]
        filled_stalls = int(((tesla.stalls <= 0) & (stalls > 0)).sum())
        filled_kw = int((~(tesla.kw > 0) & (kw > 0)).sum())
    rest = irve_to_sites(irve.select(~dup))
    out = ChargerSites(
        t.name + rest.name, np.concatenate([t.lat_deg, rest.lat_deg]), np.concatenate([t.lon_deg, rest.lon_deg]),
        np.concatenate([stalls, rest.stalls]).astype(np.int32), np.concatenate([kw, rest.kw]).astype(np.float32),
        t.country + rest.country, None,
        (t.network if t.network is not None else [TESLA] * len(t)) + rest.network,
        np.concatenate([conn, rest.connectors]).astype(np.int32), sid + rest.station_id, dict(rest.info),
        np.concatenate([np.zeros(len(t), np.float32), rest.kw_ccs]).astype(np.float32),
        np.concatenate([np.zeros(len(t), np.float32), rest.kw_chademo]).astype(np.float32))
    out.info["merge"] = {"radius_m": float(radius_m), "tesla_list_sites": len(t), "irve_sites": len(irve),
                         "irve_tesla_sites": int(irve.is_tesla.sum()), "irve_tesla_deduped": int(dup.sum()),
                         "tesla_list_sites_matched": int(matched.sum()),
                         "irve_tesla_kept": int((irve.is_tesla & ~dup).sum()),
                         "tesla_stalls_filled": filled_stalls, "tesla_kw_filled": filled_kw, "sites": len(out)}
    return out


def resolve_chargers(region: str, year_or_key: str | int | None = None) -> str | None:
    """The charger source key a region uses for ``year_or_key``.

    Parameters
    ----------
    region : str
        Region key (``us``, ``us-core``, ``fr``, ``jp``, ``jp-mlit``, ``osm`` or ``osm:PATH``).
    year_or_key : str, int or None
        ``None``: the region's default (:data:`DEFAULT_CHARGERS`); a network year (``"2021"``, ``"2022"``,
        ``"2026"``, see :data:`YEAR_CHARGERS`); ``"tesla"``: the Tesla list of :data:`TESLA_CHARGERS`; a source key
        of :data:`READERS`; ``"none"``: no chargers; or
        the path of a charger file (:mod:`vega_core.data.charger_files`: a value with a ``/``, ending with
        ``.csv``, ``.json`` or ``.gz``, or naming an existing file), for any region.

    Returns
    -------
    The source key (``file:/abs/path`` for a charger file), or None for no chargers.

    Raises
    ------
    ValueError
        for an unknown source or year, a year with no list covering the region, or a charger file that does
        not exist.
    """
    from vega_core.data import charger_files

    reg = "osm" if str(region).lower().startswith("osm") else str(region).strip().lower()
    if year_or_key is None:
        return DEFAULT_CHARGERS.get(reg)
    x = str(year_or_key).strip().lower()
    if x == "none":
        return None
    if x == "tesla" and reg in TESLA_CHARGERS:
        return TESLA_CHARGERS[reg]
    if x in READERS or x in MERGED_CHARGERS:
        return x
    if x in REGION_CHOICES.get(reg, {}):
        return REGION_CHOICES[reg][x]
    if x not in YEAR_CHARGERS and charger_files.looks_like_path(year_or_key):
        return charger_files.file_key(year_or_key)
    if x in YEAR_CHARGERS:
        by = YEAR_CHARGERS[x]
        key = by.get(reg, by.get("*"))
        if key is None:
            latest = max(y for y, t in YEAR_CHARGERS.items() if reg in t or "*" in t)
            raise ValueError(f"no {x} charger list covers {reg}; use {latest}")
        return key
    if any(x in c for c in REGION_CHOICES.values()):
        where = ", ".join(r for r, c in REGION_CHOICES.items() if x in c)
        raise ValueError(f"charger choice {x!r} covers {where} only (the IRVE file is France's); choices for "
                         f"{reg}: {', '.join(charger_choices(reg))}, or a charger file (CSV or JSON)")
    raise ValueError(f"unknown charger source {year_or_key!r}; choices for {reg}: {', '.join(charger_choices(reg))}, "
                     f"or the path of a charger file (CSV or JSON: {charger_files.SCHEMA_HELP})")


def charger_choices(region: str) -> list[str]:
    """Every ``--chargers`` value of ``region``: the years covering it, its own choices (``irve``, ``all``),
    the source keys and ``none``."""
    reg = "osm" if str(region).lower().startswith("osm") else str(region).strip().lower()
    years = [y for y, t in YEAR_CHARGERS.items() if reg in t or "*" in t]
    return [*years, "tesla", *REGION_CHOICES.get(reg, {}), *READERS, *MERGED_CHARGERS, "none"]


_DAMAGE = ("?", "\ufffd")


def _fold(s: str) -> str:
    """ASCII-fold: NFKD, combining marks dropped."""
    return "".join(ch for ch in unicodedata.normalize("NFKD", s) if not unicodedata.combining(ch))


def _tidy(s: str) -> str:
    """Collapse whitespace, no space before a comma, no leading/trailing space."""
    return re.sub(r"\s+,", ",", re.sub(r"\s+", " ", s)).strip()


def _explains(damaged: str, proper: str) -> bool:
    """Whether ``damaged`` is ``proper`` after its non-ASCII characters were lost.

    Accepted: each non-ASCII character replaced by one ASCII character (``Choteauroux``/``Châteauroux``,
    ``Hamamatsu ??``/``Hamamatsu 浜松``); the ASCII-folded name (``Chalon-sur-Saone``); the name with its
    non-ASCII characters deleted (whitespace tidied).
    """
    if damaged == proper or proper.isascii() or not damaged.isascii():
        return False
    if len(damaged) == len(proper) and all(a == b or ord(b) > 127 for a, b in zip(damaged, proper, strict=True)):
        return True
    return damaged == _fold(proper) or _tidy(damaged) == _tidy("".join(ch for ch in proper if ord(ch) < 128))


def repair_names(sites: ChargerSites, refs: list[ChargerSites], max_km: float = NAME_REPAIR_KM) -> ChargerSites:
    """Repair names that lost their non-ASCII characters, from nearby reference sites.

    A site's name is replaced by the name of the nearest reference site within ``max_km`` whose name
    :func:`_explains` the damage; failing that, ``?`` runs standing as their own word (``Hamamatsu ??,
    Japan``, ``High Speed ??Rail``) are dropped. Every other name is kept. Returns a copy with ``name_fix``.
    """
    from scipy.spatial import cKDTree

    from vega_core.geo import EARTH_RADIUS_KM, unit_xyz

    fix = np.zeros(len(sites), np.int8)
    names = list(sites.name)
    # only reference names with non-ASCII characters can explain a damage
    r_name, r_lat, r_lon = [], [], []
    for r in refs:
        keep = np.array([not n.isascii() for n in r.name], dtype=bool)
        r_name += [n for n, k in zip(r.name, keep, strict=True) if k]
        r_lat.append(r.lat_deg[keep])
        r_lon.append(r.lon_deg[keep])
    if r_name and len(sites):
        rxyz = unit_xyz(np.concatenate(r_lat), np.concatenate(r_lon))
        sxyz = unit_xyz(sites.lat_deg, sites.lon_deg)
        chord = 2.0 * np.sin(max_km / EARTH_RADIUS_KM / 2.0)
        hits = cKDTree(rxyz).query_ball_point(sxyz, chord)
        for i in np.flatnonzero([len(h) > 0 for h in hits]):
            h = np.asarray(hits[i])
            for j in h[np.argsort(np.linalg.norm(rxyz[h] - sxyz[i], axis=1), kind="stable")]:
                if _explains(names[i], r_name[j]):
                    names[i] = r_name[j]
                    fix[i] = 1
                    break
    for i, n in enumerate(names):
        if fix[i] == 0 and any(d in n for d in _DAMAGE):
            t = _tidy(re.sub(r"(?:(?<=\s)|^)[?\ufffd]+", "", n))
            if t != n and t:
                names[i] = t
                fix[i] = 2
    return replace(sites, name=names, country=list(sites.country), name_fix=fix, info=dict(sites.info))


def load_name_references() -> list[ChargerSites]:
    """The :data:`NAME_REFERENCES` lists (every site, any status), fetched if needed."""
    from vega_core.data.sources import fetch_file

    out = []
    for key in NAME_REFERENCES:
        path = fetch_file(key, verify_existing=True)
        out.append(read_allsites_json(path, open_only=False) if key == "sc-allsites-2021" else READERS[key](path))
    return out


def load_chargers(source_key: str, countries: tuple[str, ...] | None = None,
                  repair: bool = True) -> ChargerSites:
    """Fetch (if needed) and read the charger source ``source_key``, optionally keeping ``countries``.

    For ``sc-csv-2022`` (whose non-ASCII characters were lost upstream) names are repaired with
    :func:`repair_names` from :data:`NAME_REFERENCES` unless ``repair`` is false. A charger file
    (``file:PATH``, :func:`resolve_chargers`) is read by :func:`read_charger_file` and never filtered by
    ``countries`` (its sites attach by distance to the region's roads).
    """
    from vega_core.data import charger_files
    from vega_core.data.sources import fetch_file

    if charger_files.is_file_key(source_key):
        return read_charger_file(charger_files.key_path(source_key))

    if source_key in MERGED_CHARGERS:
        from vega_core.data.irve import read_irve

        irve_key, tesla_key = MERGED_CHARGERS[source_key]
        irve = read_irve(fetch_file(irve_key, verify_existing=True))
        tesla = load_chargers(tesla_key, countries, repair)
        return merge_irve_tesla(irve, tesla)
    if source_key not in READERS:
        raise ValueError(f"unknown charger source {source_key!r}; use one of {', '.join([*READERS, *MERGED_CHARGERS])}")
    sites = READERS[source_key](fetch_file(source_key, verify_existing=True))
    if countries:
        sites = sites.in_country(*countries)
    if repair and source_key == "sc-csv-2022":
        sites = repair_names(sites, load_name_references())
    return sites


@dataclass
class SnapResult:
    """Sites snapped to graph nodes (:func:`snap_to_graph`; not used by the region build any more)."""

    sites: ChargerSites
    """the snapped sites (subset of the input)"""
    node: np.ndarray
    """(C,) int32 graph node of each snapped site"""
    dist_km: np.ndarray
    """(C,) float64 distance site -> node, km"""
    unsnapped: int
    """number of input sites farther than the threshold from every node"""


def snap_to_graph(sites: ChargerSites, lat_deg: np.ndarray, lon_deg: np.ndarray,
                  max_km: float = SNAP_MAX_KM) -> SnapResult:
    """Snap each site to its nearest node (within ``max_km``) using a unit-sphere KD-tree.

    Kept as a helper: region graphs give each site its own node instead
    (:func:`vega_core.graph.stations.attach_stations`).

    Parameters
    ----------
    sites : ChargerSites
    lat_deg, lon_deg : (N,) float64
        Graph node coordinates, degrees.
    max_km : float
        Snap threshold, km.
    """
    from scipy.spatial import cKDTree

    from vega_core.geo import EARTH_RADIUS_KM, unit_xyz

    if len(sites) == 0:
        return SnapResult(sites, np.zeros(0, np.int32), np.zeros(0), 0)
    tree = cKDTree(unit_xyz(lat_deg, lon_deg))
    chord, idx = tree.query(unit_xyz(sites.lat_deg, sites.lon_deg))
    d = 2.0 * EARTH_RADIUS_KM * np.arcsin(np.clip(chord / 2.0, 0.0, 1.0))
    ok = d <= max_km
    return SnapResult(sites.select(ok), idx[ok].astype(np.int32), d[ok], int((~ok).sum()))
