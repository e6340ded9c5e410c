"""Trip queries for :func:`vega_core.batch.run_batch`: read from CSV / JSONL, or drawn at random.

Input format
------------
One query per CSV row (with a header line) or per JSONL line (one JSON object a line). Fields:

==============  ==========================================================================================
``from``        a named place or ``"lat,lon"`` (as ``vega plan --from``; quote it in CSV: ``"48.85,2.35"``)
``to``          a named place or ``"lat,lon"``
``id``          optional key of the row in the output (default: the row's number, 1-based, blank lines and
                the header not counted); rows are resumed by ``(id, planner)``
``soc``         optional start SoC, % (default: the batch's ``--soc`` / ``PlanOptions``)
``reserve``     optional reserve, %;  ``arrive``: minimum arrival SoC, %;  ``cap``: charge cap, %
``overhead``    optional minutes per charging stop
``vehicle``     optional vehicle preset or JSON file (default: the batch's ``--vehicle``)
==============  ==========================================================================================

Empty CSV cells (and JSON ``null``) mean "the batch's default". A row with an unknown field, a missing
``from`` / ``to`` or a value that is not a number is kept as a :class:`Pair` with :attr:`Pair.error` set: the
batch records that error for the row and goes on.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from vega_core.graph.road_graph import RoadGraph

#: per-row numeric trip options: input field -> :class:`~vega_core.planners.trip.PlanOptions` field
OPTION_FIELDS: dict[str, str] = {"soc": "initial_soc_pct", "reserve": "reserve_pct", "arrive": "arrive_pct",
                                 "cap": "charge_cap_pct", "overhead": "stop_overhead_min", "payload_kg": "payload_kg",
                                 "battery_health": "battery_health_pct", "speed_factor": "speed_factor",
                                 "max_speed_kmh": "max_speed_kmh"}
#: every field an input row may have
KNOWN_FIELDS = ("id", "from", "to", *OPTION_FIELDS, "vehicle")
_RANDOM_CHUNK = 1024  #: node pairs drawn per round by :func:`random_pairs`


@dataclass(frozen=True)
class Pair:
    """One trip query of a batch.

    Attributes
    ----------
    id : str                 key of the query in the output (unique within a batch)
    origin : str             a named place or ``"lat,lon"``
    destination : str        a named place or ``"lat,lon"``
    options : dict           per-row option overrides, ``PlanOptions`` field -> value (e.g. ``initial_soc_pct``)
    vehicle : str or None    vehicle preset or JSON file (None: the batch's vehicle)
    error : str              why the row is unusable ("" when it is fine); the batch records it, plans nothing
    index : int              position in the batch (set by the reader; orders the result table)
    """

    id: str
    origin: str
    destination: str
    options: dict = field(default_factory=dict)
    vehicle: str | None = None
    error: str = ""
    index: int = 0

    @property
    def soc(self) -> float | None:
        """The row's start SoC override, % (None: the batch's)."""
        return self.options.get("initial_soc_pct")


def _number(name: str, value) -> float | None:
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a number, got {str(value)[:40]!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return x


def _text(value) -> str:
    return "" if value is None else str(value).strip()


def pair_from_record(record: Mapping, default_id: str, index: int = 0) -> Pair:
    """A :class:`Pair` from one input row (a mapping of the fields above); problems go to :attr:`Pair.error`."""
    rid = _text(record.get("id")) or default_id
    origin, dest = _text(record.get("from")), _text(record.get("to"))
    try:
        unknown = sorted(str(k) for k in record if k not in KNOWN_FIELDS)
        if unknown:
            raise ValueError(f"unknown field(s) {', '.join(unknown)}; known: {', '.join(KNOWN_FIELDS)}")
        if not origin or not dest:
            raise ValueError("'from' and 'to' are required (a place name or 'lat,lon')")
        opts = {f: x for k, f in OPTION_FIELDS.items() if (x := _number(k, record.get(k))) is not None}
        vehicle = _text(record.get("vehicle")) or None
    except ValueError as exc:
        return Pair(rid, origin, dest, error=str(exc), index=index)
    return Pair(rid, origin, dest, opts, vehicle, index=index)


def _dedupe(pairs: Iterable[Pair]) -> list[Pair]:
    """Pairs with a duplicate id keep the first; the others become error rows with a ``#N`` suffix."""
    seen: set[str] = set()
    out = []
    for p in pairs:
        if p.id in seen:
            new_id = f"{p.id}#{p.index + 1}"
            p = Pair(new_id, p.origin, p.destination, index=p.index,
                     error=f"duplicate id {p.id!r} (row {p.index + 1}); ids must be unique")
        seen.add(p.id)
        out.append(p)
    return out


def _csv_records(path: Path) -> Iterator[tuple[int, dict | str]]:
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            return
        header = [h.strip() for h in header]
        dup = sorted({h for h in header if h and header.count(h) > 1})
        if dup:
            raise ValueError(f"{path}: the CSV header names {', '.join(repr(d) for d in dup)} more than once: "
                             "give each column once")
        if "from" not in header or "to" not in header:
            raise ValueError(f"{path}: the CSV header must name the columns 'from' and 'to' (got "
                             f"{','.join(header) or 'nothing'}); e.g. 'from,to,soc'")
        n = 0
        while True:
            try:
                cells = next(reader)
            except StopIteration:
                break
            except csv.Error as exc:  # e.g. a cell over the csv module's field limit: that row is an error row
                n += 1
                yield n, f"unreadable CSV row ({exc})"
                continue
            if not any(c.strip() for c in cells):
                continue
            n += 1
            if len(cells) != len(header):
                yield n, (f"{len(cells)} cells where the header has {len(header)} (a 'lat,lon' value must be "
                          f"quoted: \"48.85,2.35\")")
                continue
            yield n, dict(zip(header, cells, strict=True))


def _jsonl_records(path: Path) -> Iterator[tuple[int, dict | str]]:
    with open(path, encoding="utf-8-sig") as f:  # (a byte-order mark before the first row is accepted)
        n = 0
        for line in f:
            if not line.strip():
                continue
            n += 1
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                yield n, f"not a JSON object ({exc.msg} at column {exc.colno})"
                continue
            except (RecursionError, ValueError) as exc:  # nesting too deep, an integer of too many digits
                yield n, f"not a usable JSON object ({type(exc).__name__}: nested too deep or a number too long)"
                continue
            yield n, rec if isinstance(rec, dict) else f"not a JSON object (a {type(rec).__name__})"


def input_format(path: str | Path) -> str:
    """``"csv"`` or ``"jsonl"`` from the file name (``.csv``; ``.jsonl`` / ``.ndjson`` / ``.json``), else from
    the first non-blank character (``{``: JSONL)."""
    p = Path(path)
    suf = p.suffix.lower()
    if suf == ".csv":
        return "csv"
    if suf in (".jsonl", ".ndjson", ".json"):
        return "jsonl"
    with open(p, encoding="utf-8-sig") as f:
        head = f.read(4096).lstrip()
    return "jsonl" if head.startswith("{") else "csv"


def read_pairs(path: str | Path) -> list[Pair]:
    """The queries of a CSV or JSONL file (see the module docstring).

    Raises
    ------
    FileNotFoundError
        for a missing file.
    ValueError
        for a CSV file without ``from`` / ``to`` columns. A bad *row* never raises: it becomes a
        :class:`Pair` with :attr:`Pair.error` set.
    """
    p = Path(path)
    records = _csv_records(p) if input_format(p) == "csv" else _jsonl_records(p)
    out = []
    for i, (n, rec) in enumerate(records):
        if isinstance(rec, str):
            out.append(Pair(str(n), "", "", error=f"row {n}: {rec}", index=i))
        else:
            out.append(pair_from_record(rec, str(n), index=i))
    return _dedupe(out)


def pairs_from_records(records: Iterable[Mapping | Pair | tuple]) -> list[Pair]:
    """Queries from Python objects: :class:`Pair`, mappings with the input fields, or ``(from, to)`` /
    ``(from, to, soc)`` tuples. Ids default to the 1-based position."""
    out = []
    for i, r in enumerate(records):
        if isinstance(r, Pair):
            out.append(Pair(r.id, r.origin, r.destination, dict(r.options), r.vehicle, r.error, index=i))
        elif isinstance(r, Mapping):
            out.append(pair_from_record(r, str(i + 1), index=i))
        elif isinstance(r, (tuple, list)) and len(r) in (2, 3):
            rec = {"from": r[0], "to": r[1]} | ({"soc": r[2]} if len(r) == 3 else {})
            out.append(pair_from_record(rec, str(i + 1), index=i))
        else:
            out.append(Pair(str(i + 1), "", "", error=f"query {i + 1}: expected a mapping, a Pair or a (from, to) "
                                                       f"tuple, got {type(r).__name__}", index=i))
    return _dedupe(out)


def random_pairs(graph: RoadGraph, n: int, seed: int = 0, min_km: float = 0.0,
                 max_km: float | None = None) -> list[Pair]:
    """``n`` random pairs of distinct road nodes of ``graph`` (charging-site nodes excluded), reproducible.

    Parameters
    ----------
    graph : RoadGraph
    n : int
        Number of pairs.
    seed : int
        Seed of :func:`numpy.random.default_rng`; the same graph, ``n``, seed and limits give the same pairs.
    min_km, max_km : float
        Straight-line (great-circle) distance limits between the two nodes, km.

    Returns
    -------
    list of Pair
        Places as ``"lat,lon"`` with 7 decimals (they snap back to the drawn nodes); ids
        ``random-s{seed}-{i}`` so that a batch with another seed never resumes these rows. The first ``n``
        pairs of a seed do not depend on ``n`` (a larger batch with the same seed resumes a smaller one).
    """
    import numpy as np

    from vega_core.geo import haversine_km

    if n < 0:
        raise ValueError(f"the number of random pairs must be >= 0, got {n}")
    if max_km is not None and max_km <= min_km:
        raise ValueError(f"max_km ({max_km:g}) must be above min_km ({min_km:g})")
    road = np.flatnonzero(~graph.is_site_node)
    if road.size < 2:
        raise ValueError(f"the {graph.region} graph has fewer than two road nodes")
    rng = np.random.default_rng(seed)
    lat, lon = graph.lat_deg, graph.lon_deg
    out: list[Pair] = []
    tries = 0
    while len(out) < n:
        if tries > 100 * _RANDOM_CHUNK + 200 * n:
            raise ValueError(f"could not draw {n} pairs {min_km:g}-{max_km} km apart on {graph.region} "
                             f"(got {len(out)}): widen the distance limits")
        m = _RANDOM_CHUNK  # fixed, so that the pairs of a seed are one sequence: N pairs are a prefix of N + k
        a, b = road[rng.integers(road.size, size=m)], road[rng.integers(road.size, size=m)]
        d = haversine_km(lat[a], lon[a], lat[b], lon[b])
        ok = (a != b) & (d >= min_km) & ((d <= max_km) if max_km is not None else True)
        tries += m
        for x, y in zip(a[ok], b[ok], strict=True):
            if len(out) == n:
                break
            i = len(out)
            out.append(Pair(f"random-s{seed}-{i}", f"{lat[x]:.7f},{lon[x]:.7f}", f"{lat[y]:.7f},{lon[y]:.7f}",
                            index=i))
    return out
