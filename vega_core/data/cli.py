"""``vega data``: list/fetch sources, build and inspect region graphs.

Subcommands
-----------
``vega data sources [--json]``        the source table: key, whether it has a pinned public origin or is
                                      mirror-only, what stops working without it, files, origin, licence
``vega data fetch [SOURCE ...|--all]`` copy from ``$VEGA_MIRROR`` or download (progress, size/sha256 check)
``vega data build REGION [--force]``  build a region graph into the user cache (us, us-core, fr, jp, jp-mlit,
                                      osm:PATH)
``vega data info REGION [--json]``    nodes, edges, chargers (attached / unattached, access legs), components
                                      dropped, bbox, total km, build time, terrain (DEM grids used and the
                                      nodes each served, elevation range, total climb)

``--chargers`` (build, info): a network year (``2022``, ``2026``), for fr ``irve`` (every DC site of the national
IRVE file) or ``all`` (IRVE + the 2026 Tesla list, each Supercharger once), a source key (``vega data sources``)
or ``none``, or in any region a charger FILE (VEGA's CSV/JSON schema, a US DOE AFDC station CSV, Open Charge
Map POI JSON); default: the most recent Tesla list covering the region. ``info`` reports the sites per network
and, for IRVE, the reader's skip counts and the file's snapshot (date, sha256); for a charger file its format,
sha256, the reader's skip and fix counts and the sites attached (``charger_file``).
"""

from __future__ import annotations

import argparse
import sys

from vega_core import REGION_NAMES
from vega_core.io import strict_json

INFO_KEYS = ("region", "nodes", "edges", "chargers", "chargers_unattached", "charger_sites_considered",
             "charger_source", "charger_attach_mode", "charger_attach_max_km", "charger_attach_mean_km",
             "charger_attach_worst_km", "charger_edges_split", "charger_leg_detour_factor", "charger_leg_speed_kmh", "charger_networks",
             "charger_connectors", "charger_irve", "charger_merge", "charger_file", "components_dropped",
             "nodes_dropped", "bbox", "total_km", "road_km", "build_s", "built_at", "source", "tm_commit",
             "road_classes", "terrain", "cache_file")


def terrain_summary(terrain: dict | None) -> str:
    """One-paragraph text of a graph's ``meta["terrain"]`` (:func:`vega_core.terrain.add_terrain`)."""
    if not terrain:
        return "none (graph built without terrain)"
    grids = ", ".join(f"{r['grid']} ({r['resolution']}) {r.get('nodes', 0):,} nodes" for r in terrain["grids"]
                      if r.get("nodes", 0) or r.get("interior_samples", 0))
    lo, hi = terrain["elev_m_range"] or (float("nan"), float("nan"))
    text = (f"grids: {grids}; elevation {lo:,.0f} to {hi:,.0f} m; climb {terrain['climb_m_total'] / 1e3:,.1f} km "
            f"over all directed edges; {terrain['sub_segments']:,} sub-segments <= "
            f"{terrain['params']['max_seg_km']:g} km")
    if terrain.get("missing"):
        text += f"; not available: {', '.join(terrain['missing'])}"
    return text


def plain_rows(header: list[str], rows: list[list[str]]) -> str:
    """Rows as plain text for a pipe or a file: one line a row (header first), columns space-aligned, nothing
    wrapped or cut; the last column is not padded (no trailing spaces)."""
    table = [[" ".join(str(c).split()) or "-" for c in r] for r in [header, *rows]]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r[:-1], widths[:-1], strict=True)) + "  " + r[-1]
                     for r in table) + "\n"


def is_terminal() -> bool:
    """Whether stdout is a terminal (rich tables), else plain rows (:func:`plain_rows`)."""
    try:
        return sys.stdout.isatty()
    except (AttributeError, ValueError):  # replaced or closed stdout
        return False


def _file_names(s) -> str:
    names = [f.name for f in s.files]
    return ", ".join(names) if len(names) <= 4 else f"{names[0]}, ..., {names[-1]} ({len(names)} files)"


def _cmd_sources(args) -> int:
    from vega_core.data.sources import SOURCES

    if args.json:
        print(strict_json({k: {"description": s.description, "origin": s.origin, "licence": s.licence,
                               "availability": s.availability,
                               "pinned_origin": s.availability not in ("mirror-only", "public-daily"),
                               "public_origin": s.availability != "mirror-only",
                               "without": s.without,
                               "files": [{"name": f.name, "mirror": f.mirror, "url": f.url, "size": f.size,
                                          "sha256": f.sha256, "url_changes": f.url_changes,
                                          "package": f.package.requirement if f.package else None}
                                         for f in s.files]} for k, s in SOURCES.items()}))
        return 0
    if not is_terminal():  # a pipe or a file: one source a line, never wrapped
        sys.stdout.write(plain_rows(
            ["key", "availability", "files", "size, sha256", "without it", "licence", "origin"],
            [[s.key, s.availability, _file_names(s), _total_size(s), s.without, s.licence, s.origin]
             for s in SOURCES.values()]))
        return 0
    from rich.console import Console
    from rich.table import Table

    t = Table(title="VEGA data sources (full sha256: --json)")
    t.add_column("key", no_wrap=True)
    for c in ("availability", "without it", "files", "size, sha256", "origin", "licence"):
        t.add_column(c, overflow="fold")
    for s in SOURCES.values():
        t.add_row(s.key, s.availability, s.without, "\n".join(f.name for f in s.files),
                  "\n".join(_size_sha(f) for f in s.files), s.origin, s.licence)
    Console().print(t)
    return 0


def _total_size(s) -> str:
    """One file: its size and the start of its sha256 (``1.4 MB 823d9841``); several: their total size."""
    if len(s.files) == 1:
        f = s.files[0]
        return ("?" if f.size is None else _size(f.size)) + (f" {f.sha256[:8]}" if f.sha256 else "")
    if any(f.size is None for f in s.files):
        return "?"
    return f"{_size(sum(f.size for f in s.files))} ({len(s.files)} files)"


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 100_000 else f"{n / 1e3:.1f} kB"


def _size_sha(f) -> str:
    """``1.4 MB 823d9841…``: a file's size and the start of its sha256 (for the table)."""
    size = "?" if f.size is None else _size(f.size)
    return f"{size} {f.sha256[:8]}…" if f.sha256 else size


def _cmd_fetch(args) -> int:
    from vega_core.data.sources import SOURCES, fetch, fetch_osm_url

    keys = list(SOURCES) if args.all else args.source
    if not keys:
        raise ValueError("name a source (see 'vega data sources'), an OSM extract URL, or use --all")
    for k in keys:
        if "://" in k:
            p = fetch_osm_url(k, force=args.force, allow_http=True if args.allow_http else None)
            print(f"{k}: {p}  (build it with: vega data build osm:{p})")
            continue
        for p in fetch(k, force=args.force):
            print(f"{k}: {p}")
    return 0


def _cmd_build(args) -> int:
    from vega_core.graph.build import build_region

    g = build_region(args.region, force=args.force, chargers=args.chargers)
    print(f"{g.region}: {g.n_nodes:,} nodes, {g.n_edges:,} edges, {g.charger_node.size:,} chargers "
          f"-> {g.meta.get('cache_key')}")
    return 0


def region_info(region: str, chargers: str | None = None) -> dict:
    """The ``vega data info`` dictionary of a region (builds it on first use)."""
    from vega_core.graph.build import cache_path, load_region

    g = load_region(region, chargers=chargers)
    m = dict(g.meta)
    m["cache_file"] = str(cache_path(region, chargers))
    return {k: m.get(k) for k in INFO_KEYS}


def _cmd_info(args) -> int:
    info = region_info(args.region, args.chargers)
    if args.json:
        print(strict_json(info))
        return 0
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"region {info['region']}", show_header=False)
    for k, v in info.items():
        if k == "bbox" and v:
            v = "[" + ", ".join(f"{x:.4f}" for x in v) + "]  (min_lat, min_lon, max_lat, max_lon)"
        elif k == "terrain":
            v = terrain_summary(v)
        elif k == "charger_networks" and isinstance(v, dict):
            v = ", ".join(f"{n or '?'} {c:,}" for n, c in v.items())
        elif k in ("charger_connectors", "charger_merge") and isinstance(v, dict):
            v = ", ".join(f"{n} {c:,}" if isinstance(c, int) else f"{n} {c}" for n, c in v.items())
        elif k == "charger_irve" and isinstance(v, dict):
            snap, dl = v.get("snapshot") or {}, v.get("downloaded")
            v = (f"{v.get('source')}: snapshot {snap.get('date')} sha256 {str(snap.get('sha256'))[:12]}… "
                 f"({'downloaded ' + str(dl.get('downloaded_at')) if dl else 'the mirror snapshot'}); "
                 + ", ".join(f"{n} {c:,}" for n, c in (v.get("counts") or {}).items()))
        elif k == "charger_file" and isinstance(v, dict):
            v = (f"{v.get('name')} ({v.get('format')} format, sha256 {str(v.get('sha256'))[:12]}…): "
                 f"{v.get('attached', 0):,} of {v.get('considered', 0):,} sites attached; "
                 + ", ".join(f"{n} {c:,}" for n, c in (v.get("counts") or {}).items()))
        elif isinstance(v, float):
            v = f"{v:,.1f}" if abs(v) >= 100 else f"{v:.3f}"
        elif isinstance(v, int):
            v = f"{v:,}"
        t.add_row(k, str(v))
    Console().print(t)
    return 0


def register(subparsers) -> None:
    """Add the ``data`` command group."""
    p = subparsers.add_parser("data", help="fetch sources, build/inspect region graphs",
                              description=__doc__.replace("``", ""),  # plain text, not RST
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="data_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])

    s = sub.add_parser("sources", help="list the data sources: public origin or mirror-only, what needs them",
                       description="The data sources: for each, whether it has a pinned public origin (a URL or "
                                   "a package, checked by sha256) or is mirror-only (VEGA_MIRROR), what stops "
                                   "working without it, its files, origin and licence. Piped or redirected: "
                                   "one source a line, nothing wrapped.")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(func=_cmd_sources)

    f = sub.add_parser("fetch", help="fetch source files (from $VEGA_MIRROR or their public URL)")
    f.add_argument("source", nargs="*", help="source keys (see 'vega data sources') or URLs of .osm.pbf extracts")
    f.add_argument("--all", action="store_true", help="fetch every source")
    f.add_argument("--force", action="store_true", help="fetch again even when present")
    f.add_argument("--allow-http", action="store_true",
                   help="accept plain http:// OSM URLs (no integrity or authenticity; default: https only)")
    f.set_defaults(func=_cmd_fetch)

    b = sub.add_parser("build", help="build a region graph into the user cache")
    b.add_argument("region", help=REGION_NAMES)
    b.add_argument("--force", action="store_true", help="rebuild even when cached")
    b.add_argument("--chargers", default=None, metavar="LIST|FILE",
                   help="charger list: 'tesla', a year (2022, 2026), for fr 'irve' (every IRVE DC site) or 'all' "
                        "(IRVE + the 2026 Tesla list), a source key, 'none', or in any region a charger FILE "
                        "(CSV/JSON with lat, lon, ...; an AFDC station CSV; Open Charge Map JSON) (default: every "
                        "fast charger mirrored for the region: fr all, elsewhere the most recent Tesla list)")
    b.set_defaults(func=_cmd_build)

    i = sub.add_parser("info", help="statistics of a region graph (builds it on first use)")
    i.add_argument("region", help=REGION_NAMES)
    i.add_argument("--json", action="store_true", help="print JSON (keys nodes, edges, chargers, bbox, total_km, ...)")
    i.add_argument("--chargers", default=None, metavar="LIST|FILE",
                   help="charger list: 'tesla', a year (2022, 2026), for fr 'irve' or 'all', a source key, 'none', or a "
                        "charger FILE (CSV/JSON, AFDC CSV, Open Charge Map JSON; the reader's counts are shown) "
                        "(default per region)")
    i.set_defaults(func=_cmd_info)
