"""``vega serve``: the route explorer web app."""

from __future__ import annotations

import argparse
import time


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "serve", help="the route explorer web app (viser)",
        description="Serve the route explorer: the region's road network, preset trips, every planner side "
                    "by side, a SoC timeline and export. Open the printed URL in a browser.")
    p.add_argument("--region", default="fr", help="region graph to show (us, fr, jp, ...; default: fr)")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default: localhost only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one is used)")
    p.add_argument("--vehicle", action="append", default=[], metavar="FILE",
                   help="extra vehicle preset JSON file for the vehicle dropdown (repeatable)")
    p.add_argument("--max-segments", type=int, default=None,
                   help="segment budget of the simplified network drawing (default 12000)")
    p.set_defaults(func=_serve)


def build_app(region: str, vehicle_files: list[str] | None = None, max_segments: int | None = None):
    """An :class:`~vega_viz.app.ExplorerApp` for ``region`` with the presets plus ``vehicle_files``."""
    from vega_core.energy.physics import list_presets, load_vehicle
    from vega_core.geo import region_projection
    from vega_core.graph import load_region
    from vega_viz.app import ExplorerApp
    from vega_viz.lod import LodConfig

    graph = load_region(region)
    vehicles = {}
    for spec in [*list_presets(), *(vehicle_files or [])]:
        vp = load_vehicle(spec)
        vehicles[vp.name if vp.name not in vehicles else f"{vp.name} ({spec})"] = vp
    lod = LodConfig(max_segments=max_segments) if max_segments else None
    return ExplorerApp(graph, region_projection(region), vehicles=vehicles, lod=lod)


def _serve(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    app = build_app(args.region, args.vehicle, args.max_segments)
    server = app.serve(args.host, args.port, verbose=False)
    host = "localhost" if args.host in ("127.0.0.1", "localhost") else args.host
    d = app.drawing
    print(f"VEGA explorer for {args.region!r}: {app.graph.n_nodes:,} nodes, network drawn with "
          f"{d.n_segments:,} of {d.lod.n_input:,} segments, {len(app.planners)} planner(s), "
          f"ready in {time.perf_counter() - t0:.1f} s")
    print(f"Open http://{host}:{server.get_port()}  (Ctrl+C to stop)")
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0
