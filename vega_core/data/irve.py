"""France's IRVE static charge-point file (schema "IRVE statique", data.gouv.fr / QualiCharge) as DC sites.

One row of the file is one charge point (*point de charge*, PDC); :func:`read_irve` turns the rows into fast
charging *sites* in five steps (every dropped or repaired row is counted in :attr:`IrveSites.counts`):

1. **Rows.** One pass of :mod:`csv` over the (optionally gzip) file. A row is skipped when its
   ``coordonneesXY`` (``"[lon, lat]"``) does not parse, is NaN or ``(0, 0)`` (``skipped_bad_coords``), or lies
   outside the metropolitan France + Corsica box :data:`METRO_BBOX` (the road graph's area). Rows inside one
   of the overseas boxes :data:`OVERSEAS_BBOXES` are counted apart (``skipped_overseas``). A pair written
   ``[lat, lon]`` (it lands off the coast of Somalia) whose swap falls in the box is swapped back
   (``fixed_swapped_coords``).
2. **Powers.** ``puissance_nominale`` is kW. A value above :data:`MAX_KW` is taken as W given as kW and
   divided by 1000 when the result lies in the plausible range [:data:`MIN_KW`, :data:`MAX_KW`]
   (``fixed_w_as_kw``); a value that stays out of range, is not a number, NaN, <= 0 or below :data:`MIN_KW`
   skips the row (``skipped_bad_kw`` in total, by kind in ``skipped_kw_*``).
3. **Stations.** Kept points are grouped by ``id_station_itinerance``. A point is **DC** when its power is
   >= :data:`DC_MIN_KW` or it has a CCS (``prise_type_combo_ccs``) or CHAdeMO (``prise_type_chademo``) socket;
   stations without a DC point are dropped (``no_dc``).
4. **Merge.** Some operators give each charger its own station id: DC stations of the same network
   (:func:`network_name`) whose DC-point centres lie within :data:`MERGE_RADIUS_M` of each other are merged
   into one site (single linkage, ``merged`` = stations absorbed into another). 50 m sits in the gap of the
   nearest same-network distances of the 2026-04-09 file: 1,626 DC stations have one within 5 m (one id per
   charger), 54 more within 5-40 m, only 6 at 40-50 m, then the counts rise again (16 at 50-60 m, 55 at
   60-100 m, 130 at 100-150 m: neighbouring sites, e.g. both sides of a motorway).
5. **Sites.** A site's position is the mean of its DC points, its ``kw`` the highest DC-point power, its
   ``stalls`` the number of its DC points, its ``connectors`` the bitmask union of the sockets of *all* its
   points (AC points included, so a Type 2 AC point at a DC site shows as :data:`TYPE2`). Per plug, ``kw_ccs``
   is the highest power of its DC points with a CCS socket and ``kw_chademo`` of those with a CHAdeMO socket
   (0: the site has no such point), so that a car charges at the power of the points it can plug into.

Networks: the brand (``nom_enseigne``) falling back to the operator (``nom_operateur``), normalised by
:func:`normalise_name` (case, accents, punctuation, whitespace, legal suffixes) and mapped through
:data:`NETWORK_ALIASES`, the table of the ~40 largest DC networks of the 2026-04-09 file. The brand field is
often not a brand (the station name, a number, the host shop: "Howdens", "McDonald's - Dijon"), so the rule
is: a known network from the brand, else a known network from the operator, else the cleaned brand (when it is
not the station name nor a number), else the cleaned operator. The raw operator is kept in
:attr:`IrveSites.operator`. Tesla sites are flagged (:attr:`IrveSites.is_tesla`) so that they can be deduped
against the Supercharger lists with :func:`dedupe_against`.
"""

from __future__ import annotations

import csv
import gzip
import math
import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vega_core.data.files import sha256_file
from vega_core.geo import EARTH_RADIUS_KM, unit_xyz

# --- connectors (bitmask) ---------------------------------------------------------------------------------
#: Combined Charging System (Combo 2), column ``prise_type_combo_ccs``
CCS2 = 1
#: CHAdeMO, column ``prise_type_chademo``
CHADEMO = 2
#: Type 2 (AC, IEC 62196-2), column ``prise_type_2``
TYPE2 = 4
#: domestic socket type E/F, column ``prise_type_ef``
TYPE_EF = 8
#: any other socket (type 3, ...), column ``prise_type_autre``
OTHER = 16
#: Tesla's connector (NACS, SAE J3400): not an IRVE column; the Tesla lists' North American and Japanese sites
#: (:data:`vega_core.data.chargers.TESLA_CONNECTORS`)
NACS = 32
#: connector bit -> display name, in bit order
CONNECTOR_NAMES: dict[int, str] = {CCS2: "CCS2", CHADEMO: "CHAdeMO", TYPE2: "Type 2", TYPE_EF: "E/F",
                                   OTHER: "other", NACS: "NACS"}
#: socket column -> connector bit
SOCKET_COLUMNS: dict[str, int] = {"prise_type_combo_ccs": CCS2, "prise_type_chademo": CHADEMO,
                                  "prise_type_2": TYPE2, "prise_type_ef": TYPE_EF, "prise_type_autre": OTHER}

# --- rules --------------------------------------------------------------------------------------------
#: a point of at least this power (kW) is DC even without a CCS/CHAdeMO socket
DC_MIN_KW = 50.0
#: plausible charge-point power range (kW); the file's real maximum is 600 kW (likely the cabinet power:
#: bp pulse, Atlante, Ionity), the minimum 1.84 kW (a domestic socket); 0.0001 kW occurs once
MIN_KW = 1.0
MAX_KW = 1000.0
#: stations of one network closer than this are one site (m)
MERGE_RADIUS_M = 50.0
#: metropolitan France + Corsica (lat_min, lat_max, lon_min, lon_max), degrees: Ouessant -5.14 E,
#: Menton/Corsica 9.56 E, Corsica 41.33 N, Dunkirk 51.09 N. It also holds slivers of the neighbours
#: (Jersey, Geneva, ...).
METRO_BBOX = (41.3, 51.2, -5.3, 9.7)
#: overseas France (counted apart, never kept): name -> (lat_min, lat_max, lon_min, lon_max)
OVERSEAS_BBOXES: dict[str, tuple[float, float, float, float]] = {
    "Guadeloupe": (15.8, 16.6, -61.9, -61.0),
    "Martinique": (14.3, 14.9, -61.3, -60.8),
    "Guyane": (2.0, 6.0, -54.7, -51.5),
    "La Réunion": (-21.5, -20.8, 55.1, 55.9),
    "Mayotte": (-13.1, -12.6, 44.9, 45.4),
    "Saint-Pierre-et-Miquelon": (46.7, 47.2, -56.5, -56.1),
    "Saint-Martin / Saint-Barthélemy": (17.8, 18.2, -63.2, -62.7),
    "Nouvelle-Calédonie": (-22.9, -19.5, 163.5, 168.2),
    "Polynésie française": (-28.0, -7.0, -155.0, -134.0),
    "Wallis-et-Futuna": (-14.4, -13.1, -178.3, -176.0),
}

#: normalised name prefix -> network. A name matches a key when it equals the key or starts with the key and a
#: space (after :func:`normalise_name`, so "IONITY GmbH", "IONITY Maison Dieu" and "Ionity" -> "Ionity",
#: "TESLA", "Tesla France" -> "Tesla"). Chosen from the top 40 operators and brands by DC stations of the
#: 2026-04-09 file (issue 26). Not aliased on purpose: builders/operators that run other parties' networks
#: (Bouygues, SPIE CityNetworks, Citeos), so their brands (Ecocharge77, Métropolis, e-Vadea, ...) stay.
NETWORK_ALIASES: dict[str, str] = {
    "tesla": "Tesla",
    "ionity": "Ionity",
    "totalenergies": "TotalEnergies",
    "total energies": "TotalEnergies",
    "electra": "Electra",
    "fastned": "Fastned",
    "allego": "Allego",
    "power dot": "Power Dot",
    "powerdot": "Power Dot",
    "lidl": "Lidl",
    "izivia": "Izivia",
    "stations e": "Stations-e",
    "eborn": "eborn",
    "easycharge": "Easycharge",
    "easy charge": "Easycharge",
    "driveco": "Driveco",
    "nw iecharge": "IECharge",
    "iecharge": "IECharge",
    "evzen": "EVzen",
    "engie vianeo": "Engie Vianeo",
    "vianeo": "Engie Vianeo",
    "r3": "R3",
    "e totem": "E-Totem",
    "atlante": "Atlante",
    "freshmile": "Freshmile",
    "bump": "Bump",
    "plenitude": "Plenitude",
    "be charge": "Plenitude",
    "sowatt": "Sowatt",
    "zeenco": "Zeenco",
    "plug inn": "Plug Inn",
    "dream energy": "Dream Energy",
    "soregies": "Sorégies",
    "seolis": "Séolis",
    "waat": "Waat",
    "geeve": "Geeve",
    "greenspot": "Greenspot",
    "eoliberty": "Eoliberty",
    "shell recharge": "Shell Recharge",
    "e charge50": "e-charge50",
    "bp pulse": "bp pulse",
    "zunder": "Zunder",
    "qowatt": "QoWatt",
    "milence": "Milence",
    "belib": "Belib'",
    "z e n": "Z-E-N",
}
#: network name of Tesla (sites with it get ``is_tesla``)
TESLA = "Tesla"
#: radius for :func:`dedupe_against` of the IRVE Tesla sites against a Supercharger list (m). On the
#: 2026-04-09 file against the 2026-08-03 EU list (FR: 263 sites): 172 of the 262 IRVE Tesla sites match
#: within 50 m, 245 within 200 m, 247 within 300 m and no more up to 700 m; the 15 left are other sites
#: (0.7-41 km away)
TESLA_DEDUPE_RADIUS_M = 300.0

#: trailing words removed by :func:`normalise_name` (legal forms)
_LEGAL_SUFFIXES = frozenset({"sas", "sasu", "sa", "sarl", "eurl", "sca", "scop", "sem", "spl", "gmbh", "ag",
                             "bv", "nv", "ltd", "limited", "inc", "spa", "srl", "plc", "se", "llc"})
_NON_ALNUM = re.compile(r"[^0-9a-z&]+")
_DATE = re.compile(r"^\d{4}-\d{2}-\d{2}")
_TRUE = frozenset({"true", "1", "t", "yes", "oui", "vrai"})
#: columns the reader needs
REQUIRED_COLUMNS = ("nom_operateur", "nom_enseigne", "id_station_itinerance", "nom_station", "coordonneesXY",
                    "puissance_nominale", "date_maj", *SOCKET_COLUMNS)


def normalise_name(name: str) -> str:
    """Comparison key of an operator or brand: accents stripped, lower case, punctuation -> spaces, whitespace
    collapsed, trailing legal forms (SAS, SA, GmbH, ...) removed. ``"IONITY GmbH"`` -> ``"ionity"``."""
    s = unicodedata.normalize("NFKD", name or "")
    s = "".join(ch for ch in s if not unicodedata.combining(ch)).lower()
    words = _NON_ALNUM.sub(" ", s).split()
    while len(words) > 1 and words[-1] in _LEGAL_SUFFIXES:
        words.pop()
    return " ".join(words)


def alias_network(name: str) -> str | None:
    """The :data:`NETWORK_ALIASES` network of a raw name, or ``None`` when it is no known network."""
    key = normalise_name(name)
    if not key:
        return None
    words = key.split()
    for n in range(len(words), 0, -1):  # longest prefix first
        hit = NETWORK_ALIASES.get(" ".join(words[:n]))
        if hit is not None:
            return hit
    return None


def _clean_display(name: str) -> str:
    """A raw name for display: whitespace collapsed, trailing legal forms removed, case kept."""
    words = (name or "").split()
    while len(words) > 1 and normalise_name(words[-1]) in _LEGAL_SUFFIXES:
        words.pop()
    return " ".join(words)


def _usable_brand(brand: str, station_name: str) -> bool:
    """Whether ``nom_enseigne`` names a brand: not empty, not the station's own name, not a bare number."""
    key = normalise_name(brand)
    return bool(key) and brand.strip() != station_name.strip() and not key.replace(" ", "").isdigit()


def network_name(brand: str, operator: str, station_name: str = "") -> str:
    """The network of a charge point (see the module doc): a known network from the brand, else from the
    operator, else the cleaned brand when it is usable, else the cleaned operator (``""`` when both are
    empty).

    Names outside the alias table are merged by :func:`read_irve` over their :func:`normalise_name` key (the
    most frequent spelling wins), so "NORAUTO" and "Norauto" are one network."""
    usable = _usable_brand(brand, station_name)
    hit = (alias_network(brand) if usable else None) or alias_network(operator)
    if hit is not None:
        return hit
    return _clean_display(brand) if usable else _clean_display(operator)


def connector_names(mask: int) -> list[str]:
    """The connector names of one bitmask, in bit order: ``connector_names(CCS2 | TYPE2)`` -> ``["CCS2", "Type
    2"]``."""
    mask = int(mask)
    return [name for bit, name in CONNECTOR_NAMES.items() if mask & bit]


def masks_to_names(masks) -> list[list[str]]:
    """:func:`connector_names` of every mask of an array."""
    return [connector_names(m) for m in np.asarray(masks).ravel()]


@dataclass
class IrveSites:
    """DC charging sites of an IRVE static file (arrays of length S, one entry per site).

    Attributes
    ----------
    lat_deg, lon_deg : (S,) float64
        Mean position of the site's DC points.
    kw : (S,) float64
        Highest DC-point power, kW.
    kw_ccs, kw_chademo : (S,) float64
        Highest power of the site's DC points with a CCS (:data:`CCS2`) / a CHAdeMO (:data:`CHADEMO`) socket,
        kW (0: no such point). A CHAdeMO point is often slower than the site (an Ionity site's 50 kW CHAdeMO
        point beside its 350 kW CCS points).
    stalls : (S,) int32
        Number of DC points.
    connectors : (S,) int32
        Bitmask of :data:`CCS2`, :data:`CHADEMO`, :data:`TYPE2`, :data:`TYPE_EF`, :data:`OTHER` over all the
        site's points (:func:`connector_names` / :meth:`connector_lists`).
    n_stations : (S,) int32
        Station ids merged into the site (1 when none was merged).
    network, operator, name, station_id : list[str]
        Normalised network (:func:`network_name`), raw ``nom_operateur``, ``nom_station`` and
        ``id_station_itinerance`` of the site's first DC point (file order).
    is_tesla : (S,) bool
        ``network == "Tesla"``.
    counts : dict[str, int]
        ``rows`` = ``skipped_bad_coords + skipped_overseas + skipped_bad_kw + points_ac + points_dc``;
        ``stations`` (ids of kept points) = ``no_dc + merged + sites``; fixes: ``fixed_w_as_kw``,
        ``fixed_swapped_coords``; ``skipped_kw_*`` by kind; ``stations_dc`` = ``stations - no_dc``.
    snapshot : dict
        ``date`` (max ``date_maj``), ``sha256`` of the file, ``rows``, ``source`` (file name), ``path``.
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    kw: np.ndarray
    stalls: np.ndarray
    connectors: np.ndarray
    n_stations: np.ndarray
    network: list[str]
    operator: list[str]
    name: list[str]
    station_id: list[str]
    is_tesla: np.ndarray
    counts: dict[str, int] = field(default_factory=dict)
    snapshot: dict = field(default_factory=dict)
    kw_ccs: np.ndarray | None = None
    kw_chademo: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = self.lat_deg.shape[0]
        if self.kw_ccs is None:
            self.kw_ccs = np.zeros(n, np.float64)
        if self.kw_chademo is None:
            self.kw_chademo = np.zeros(n, np.float64)

    def __len__(self) -> int:
        return int(self.lat_deg.shape[0])

    def per_network(self) -> dict[str, int]:
        """Network -> number of sites, largest first (ties by name)."""
        out: dict[str, int] = {}
        for n in self.network:
            out[n] = out.get(n, 0) + 1
        return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))

    def connector_lists(self) -> list[list[str]]:
        """Connector names of every site."""
        return masks_to_names(self.connectors)

    def select(self, mask) -> IrveSites:
        """The sites where ``mask`` (bool array of length S, or indices) holds; counts and snapshot kept."""
        idx = np.flatnonzero(mask) if np.asarray(mask).dtype == bool else np.asarray(mask, dtype=np.int64)
        return IrveSites(
            lat_deg=self.lat_deg[idx], lon_deg=self.lon_deg[idx], kw=self.kw[idx], stalls=self.stalls[idx],
            connectors=self.connectors[idx], n_stations=self.n_stations[idx],
            network=[self.network[i] for i in idx], operator=[self.operator[i] for i in idx],
            name=[self.name[i] for i in idx], station_id=[self.station_id[i] for i in idx],
            is_tesla=self.is_tesla[idx], counts=dict(self.counts), snapshot=dict(self.snapshot),
            kw_ccs=self.kw_ccs[idx], kw_chademo=self.kw_chademo[idx])


def _open_text(path: Path):
    with open(path, "rb") as f:
        gz = f.read(2) == b"\x1f\x8b"
    if gz:
        return gzip.open(path, "rt", encoding="utf-8-sig", newline="")
    return open(path, encoding="utf-8-sig", newline="")


def _parse_xy(s: str) -> tuple[float, float]:
    """``"[lon, lat]"`` -> (lon, lat); NaN pair when it does not parse."""
    s = s.strip().lstrip("[").rstrip("]")
    parts = s.split(",")
    if len(parts) != 2:
        return math.nan, math.nan
    try:
        return float(parts[0]), float(parts[1])
    except ValueError:
        return math.nan, math.nan


def _parse_float(s: str) -> float:
    try:
        return float(s.strip().replace(",", "."))
    except ValueError:
        return math.nan


def _in_box(lat: np.ndarray, lon: np.ndarray, box) -> np.ndarray:
    return (lat >= box[0]) & (lat <= box[1]) & (lon >= box[2]) & (lon <= box[3])


def _components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected-component label (0..k-1, numbered by first member) of n nodes joined by edges (i, j)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(i.shape[0], dtype=np.int8), (i, j)), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    # renumber by first occurrence so site order follows file order
    _, first = np.unique(lab, return_index=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.shape[0])
    return rank[lab]


def _chord(radius_m: float) -> float:
    """Unit-sphere chord length of a great-circle distance in metres."""
    return 2.0 * math.sin(radius_m / (2.0 * EARTH_RADIUS_KM * 1000.0))


def read_irve(path: str | Path, *, merge_radius_m: float = MERGE_RADIUS_M) -> IrveSites:
    """Read an IRVE static CSV (gzip or plain) into DC charging sites (see the module doc for every rule).

    Raises ``ValueError`` when the file lacks a required column (:data:`REQUIRED_COLUMNS`)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"IRVE file not found: {path} (set VEGA_MIRROR or pass the path of the .csv.gz)")
    with _open_text(path) as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty file, expected the IRVE statique CSV header") from None
        col = {name.strip(): k for k, name in enumerate(header)}
        missing = [c for c in REQUIRED_COLUMNS if c not in col]
        if missing:
            raise ValueError(f"{path}: not an IRVE statique CSV, missing columns {missing}")
        i_op, i_br, i_sid = col["nom_operateur"], col["nom_enseigne"], col["id_station_itinerance"]
        i_nm, i_xy = col["nom_station"], col["coordonneesXY"]
        i_kw, i_dt = col["puissance_nominale"], col["date_maj"]
        i_sock = [(col[c], bit) for c, bit in SOCKET_COLUMNS.items()]
        width = max(col.values()) + 1
        sid, op, br, nm, lon, lat, kw, conn, date = [], [], [], [], [], [], [], [], ""
        for row in reader:
            if not row:
                continue
            if len(row) < width:
                row = row + [""] * (width - len(row))
            x, y = _parse_xy(row[i_xy])
            lon.append(x)
            lat.append(y)
            kw.append(_parse_float(row[i_kw]))
            m = 0
            for k, bit in i_sock:
                if row[k].strip().lower() in _TRUE:
                    m |= bit
            conn.append(m)
            sid.append(row[i_sid].strip())
            op.append(row[i_op])
            br.append(row[i_br])
            nm.append(row[i_nm])
            d = row[i_dt].strip()
            if d > date and _DATE.match(d):
                date = d
    n_rows = len(sid)
    lat_a, lon_a = np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)
    kw_a, conn_a = np.asarray(kw, dtype=np.float64), np.asarray(conn, dtype=np.int32)
    counts: dict[str, int] = {"rows": n_rows}

    # --- coordinates ----------------------------------------------------------------------------------------
    finite = np.isfinite(lat_a) & np.isfinite(lon_a)
    zero = finite & (lat_a == 0.0) & (lon_a == 0.0)
    in_metro = finite & _in_box(lat_a, lon_a, METRO_BBOX)
    overseas = np.zeros(n_rows, dtype=bool)
    for box in OVERSEAS_BBOXES.values():
        overseas |= finite & ~in_metro & _in_box(lat_a, lon_a, box)
    swapped = finite & ~zero & ~in_metro & ~overseas & _in_box(lon_a, lat_a, METRO_BBOX)
    lat_a[swapped], lon_a[swapped] = lon_a[swapped].copy(), lat_a[swapped].copy()
    good_xy = in_metro | swapped
    bad_xy = ~good_xy & ~overseas
    counts["skipped_bad_coords"] = int(bad_xy.sum())
    counts["skipped_overseas"] = int(overseas.sum())
    counts["fixed_swapped_coords"] = int(swapped.sum())

    # --- powers (only rows with usable coordinates) ---------------------------------------------------------
    as_w = kw_a / 1000.0
    w_as_kw = good_xy & np.isfinite(kw_a) & (kw_a > MAX_KW) & (as_w >= MIN_KW) & (as_w <= MAX_KW)
    kw_a[w_as_kw] /= 1000.0
    counts["fixed_w_as_kw"] = int(w_as_kw.sum())
    with np.errstate(invalid="ignore"):
        kinds = {
            "skipped_kw_nan": good_xy & ~np.isfinite(kw_a),
            "skipped_kw_nonpositive": good_xy & np.isfinite(kw_a) & (kw_a <= 0.0),
            "skipped_kw_too_low": good_xy & np.isfinite(kw_a) & (kw_a > 0.0) & (kw_a < MIN_KW),
            "skipped_kw_too_high": good_xy & np.isfinite(kw_a) & (kw_a > MAX_KW),
        }
    bad_kw = np.zeros(n_rows, dtype=bool)
    for k, v in kinds.items():
        counts[k] = int(v.sum())
        bad_kw |= v
    counts["skipped_bad_kw"] = int(bad_kw.sum())
    keep = good_xy & ~bad_kw

    # --- DC points and stations -----------------------------------------------------------------------------
    is_dc = keep & ((kw_a >= DC_MIN_KW) | ((conn_a & (CCS2 | CHADEMO)) != 0))
    counts["points_dc"] = int(is_dc.sum())
    counts["points_ac"] = int((keep & ~is_dc).sum())
    kept = np.flatnonzero(keep)
    st_index: dict[str, int] = {}
    st_of = np.fromiter((st_index.setdefault(sid[r], len(st_index)) for r in kept), dtype=np.int64,
                        count=kept.shape[0])
    n_st = len(st_index)
    counts["stations"] = n_st
    dc_k = is_dc[kept]
    st_has_dc = np.bincount(st_of[dc_k], minlength=n_st) > 0
    counts["no_dc"] = int((~st_has_dc).sum())
    counts["stations_dc"] = int(st_has_dc.sum())

    # stations with DC, numbered 0..D-1 in file order; their first DC point gives names and network
    dc_rows = kept[dc_k]
    dc_st_all = st_of[dc_k]
    st_to_d = np.full(n_st, -1, dtype=np.int64)
    st_to_d[np.flatnonzero(st_has_dc)] = np.arange(int(st_has_dc.sum()))
    d_of_dc = st_to_d[dc_st_all]
    n_d = int(st_has_dc.sum())
    _, first_pos = np.unique(d_of_dc, return_index=True)
    first_row = dc_rows[first_pos]  # (D,) row of each DC station's first DC point
    # networks: computed once per distinct (brand, operator, station-name) triple, then merged by key
    net_raw = [network_name(br[r], op[r], nm[r]) for r in first_row]
    spelling: dict[str, dict[str, int]] = {}
    for n in net_raw:
        spelling.setdefault(normalise_name(n), {}).setdefault(n, 0)
        spelling[normalise_name(n)][n] += 1
    display = {k: max(v.items(), key=lambda kv: kv[1])[0] for k, v in spelling.items()}
    net_d = [display[normalise_name(n)] for n in net_raw]

    # DC-point centre of each DC station
    cnt_d = np.bincount(d_of_dc, minlength=n_d).astype(np.float64)
    lat_d = np.bincount(d_of_dc, weights=lat_a[dc_rows], minlength=n_d) / cnt_d
    lon_d = np.bincount(d_of_dc, weights=lon_a[dc_rows], minlength=n_d) / cnt_d

    # --- merge stations of one network within merge_radius_m ------------------------------------------------
    if n_d and merge_radius_m > 0:
        from scipy.spatial import cKDTree

        net_codes = {k: c for c, k in enumerate(dict.fromkeys(net_d))}
        code_d = np.fromiter((net_codes[n] for n in net_d), dtype=np.int64, count=n_d)
        pairs = cKDTree(unit_xyz(lat_d, lon_d)).query_pairs(_chord(merge_radius_m), output_type="ndarray")
        pairs = pairs[code_d[pairs[:, 0]] == code_d[pairs[:, 1]]] if pairs.size else pairs.reshape(0, 2)
        site_of_d = _components(n_d, pairs[:, 0], pairs[:, 1])
    else:
        site_of_d = np.arange(n_d)
    n_s = int(site_of_d.max()) + 1 if n_d else 0
    counts["merged"] = n_d - n_s
    counts["sites"] = n_s

    # --- per-site aggregation (vectorised) ------------------------------------------------------------------
    site_of_dc = site_of_d[d_of_dc]
    stalls = np.bincount(site_of_dc, minlength=n_s).astype(np.int32)
    lat_s = np.bincount(site_of_dc, weights=lat_a[dc_rows], minlength=n_s) / np.maximum(stalls, 1)
    lon_s = np.bincount(site_of_dc, weights=lon_a[dc_rows], minlength=n_s) / np.maximum(stalls, 1)
    kw_s = np.zeros(n_s, dtype=np.float64)
    np.maximum.at(kw_s, site_of_dc, kw_a[dc_rows])
    plug_kw = {}  # per plug: the highest power of the site's DC points with that socket (0: none)
    for bit in (CCS2, CHADEMO):
        has = (conn_a[dc_rows] & bit) != 0
        plug_kw[bit] = np.zeros(n_s, dtype=np.float64)
        np.maximum.at(plug_kw[bit], site_of_dc[has], kw_a[dc_rows][has])
    # connectors over all kept points of the DC stations (AC points too)
    st_site = np.full(n_st, -1, dtype=np.int64)
    st_site[np.flatnonzero(st_has_dc)] = site_of_d
    site_of_kept = st_site[st_of]
    on = site_of_kept >= 0
    conn_s = np.zeros(n_s, dtype=np.int32)
    np.bitwise_or.at(conn_s, site_of_kept[on], conn_a[kept[on]])
    n_st_s = np.bincount(site_of_d, minlength=n_s).astype(np.int32)
    _, first_d = np.unique(site_of_d, return_index=True)  # first DC station (file order) of each site
    rows_s = first_row[first_d]
    network = [net_d[d] for d in first_d]
    snapshot = {"date": date or None, "sha256": sha256_file(path), "rows": n_rows, "source": path.name,
                "path": str(path)}
    return IrveSites(
        lat_deg=lat_s, lon_deg=lon_s, kw=kw_s, stalls=stalls, connectors=conn_s, n_stations=n_st_s,
        network=network, operator=[op[r].strip() for r in rows_s], name=[nm[r].strip() for r in rows_s],
        station_id=[sid[r] for r in rows_s], is_tesla=np.array([n == TESLA for n in network], dtype=bool),
        counts=counts, snapshot=snapshot, kw_ccs=plug_kw[CCS2], kw_chademo=plug_kw[CHADEMO])


def dedupe_against(sites: IrveSites, other_lat, other_lon, radius_m: float, candidates=None) -> np.ndarray:
    """Mask (length S) of the IRVE sites that duplicate a site of another list: one of its points lies within
    ``radius_m`` (great circle). ``candidates`` (bool mask, e.g. ``sites.is_tesla``) limits the test to those
    sites; the others are never duplicates. ``sites.select(~mask)`` keeps each Supercharger once when the
    Tesla list is added next to the IRVE sites (radius: :data:`TESLA_DEDUPE_RADIUS_M`)."""
    if radius_m <= 0:
        raise ValueError(f"radius_m must be > 0, got {radius_m}")
    other_lat = np.asarray(other_lat, dtype=np.float64).ravel()
    other_lon = np.asarray(other_lon, dtype=np.float64).ravel()
    if other_lat.shape != other_lon.shape:
        raise ValueError(f"other_lat and other_lon differ in length: {other_lat.shape[0]} vs "
                         f"{other_lon.shape[0]}")
    out = np.zeros(len(sites), dtype=bool)
    ok = np.isfinite(other_lat) & np.isfinite(other_lon)
    if not ok.any() or len(sites) == 0:
        return out
    from scipy.spatial import cKDTree

    tree = cKDTree(unit_xyz(other_lat[ok], other_lon[ok]))
    d, _ = tree.query(unit_xyz(sites.lat_deg, sites.lon_deg), k=1, distance_upper_bound=_chord(radius_m))
    out = np.isfinite(d)
    if candidates is not None:
        cand = np.asarray(candidates, dtype=bool)
        if cand.shape != out.shape:
            raise ValueError(f"candidates has length {cand.shape[0]}, expected {out.shape[0]} (one per site)")
        out &= cand
    return out
