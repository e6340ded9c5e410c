"""``vega serve``: the route explorer web app."""

from __future__ import annotations

import argparse
import ipaddress
import os
import signal
import sys
import threading
import time

from vega_core import REGION_NAMES

#: seconds ``vega serve`` waits, once stopped, for the planner warm-up and running plans before it exits anyway
SHUTDOWN_WAIT_S = 1.0
#: seconds between the main thread's looks at signals while it serves
SIGNAL_POLL_S = 0.25


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "serve", help="the route explorer web app (viser)",
        description="Serve the route explorer: the region's road network, preset trips, every planner side "
                    "by side, a SoC timeline and export. Open the printed URL in a browser.")
    p.add_argument("--region", default="fr", help=f"region graph to show: {REGION_NAMES} (default: fr)")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default: localhost only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; when it is busy the next free one is used and printed)")
    p.add_argument("--vehicle", action="append", default=[], metavar="FILE",
                   help="extra vehicle preset JSON file for the vehicle dropdown (repeatable)")
    p.add_argument("--chargers", default=None, metavar="LIST|FILE",
                   help="charger list: tesla, 2022, 2026, for fr also irve or all, or a charger FILE (see vega plan "
                        "--help) (default: every fast charger mirrored for the region: fr all, elsewhere the most "
                        "recent Tesla list)")
    p.add_argument("--paper", action="store_true",
                   help="serve the paper's 2022 charger list (the 'Paper setting' box then gives the paper's setting "
                        "exactly)")
    p.add_argument("--max-segments", type=int, default=None,
                   help="segment budget of the simplified network drawing (default 12000)")
    p.add_argument("--plan-workers", type=_positive_int, default=None, metavar="N",
                   help="plan jobs (and planner searches) run at once, shared by all tabs (default: one per core)")
    p.add_argument("--max-queued", type=_positive_int, default=None, metavar="N",
                   help="plan jobs waiting at most; more are refused with a message (default 4 x plan workers)")
    p.add_argument("--max-rss-mb", type=_positive_float, default=None, metavar="MB",
                   help="refuse new plan jobs while the server's resident memory is above MB (default: no bound)")
    p.add_argument("--token", default=None,
                   help="access token a tab must enter before it can plan (default: $VEGA_TOKEN; none if unset). "
                        "Prefer VEGA_TOKEN: a command-line argument is visible to other local users")
    p.set_defaults(func=_serve)


def _positive_int(text: str) -> int:
    from vega_core.io import positive_int

    return positive_int(text)


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (0.0 < v < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive finite number")
    return v


def is_loopback(host: str) -> bool:
    """``host`` binds to this machine only (localhost, 127.x, ::1)."""
    h = host.strip().strip("[]").lower()
    if h in ("localhost", "localhost.localdomain", "ip6-localhost"):
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False  # a host name: may resolve to a public interface


def host_warning(host: str, token: str | None) -> str | None:
    """The warning printed when the explorer binds beyond loopback (None for a loopback host)."""
    if is_loopback(host):
        return None
    where = "every interface" if host.strip() in ("0.0.0.0", "::", "") else f"{host!r}"
    msg = (f"warning: vega serve binds {where}: anyone who can reach this machine's port can use the explorer "
           "(and its CPU and memory) over plain HTTP; viser has no authentication of its own.")
    if token:
        msg += (" An access token is required before a tab can plan; it travels unencrypted, so put a TLS "
                "proxy or an SSH tunnel in front for untrusted networks.")
    else:
        msg += " Set an access token with --token or VEGA_TOKEN, or bind 127.0.0.1 and use an SSH tunnel."
    return msg


def port_notice(requested: int, actual: int) -> str | None:
    """The line printed when the requested port was busy and the server took another (None otherwise; port 0
    asks for any free port)."""
    if requested in (0, actual):
        return None
    return f"port {requested} is in use: serving on port {actual} instead"


def build_app(region: str, vehicle_files: list[str] | None = None, max_segments: int | None = None,
              chargers: str | None = None, **kwargs):
    """An :class:`~vega_viz.app.ExplorerApp` for ``region`` (charger network ``chargers``: ``"2022"``, ``"2026"``
    or None for the region's default) with the presets, the vehicle library and ``vehicle_files`` (``kwargs``: plan queue and
    token options of :class:`~vega_viz.app.ExplorerApp`)."""
    from vega_core.graph import load_region, region_projection
    from vega_core.vehicles.load import load_vehicle
    from vega_viz.app import ExplorerApp, default_vehicles
    from vega_viz.lod import LodConfig

    graph = load_region(region, chargers=chargers)
    vehicles = default_vehicles()  # the paper's presets, then the vehicle library
    for spec in vehicle_files or []:
        vp = load_vehicle(spec)
        vehicles[vp.name if vp.name not in vehicles else f"{vp.name} ({spec})"] = vp
    lod = LodConfig(max_segments=max_segments) if max_segments else None
    return ExplorerApp(graph, region_projection(graph), vehicles=vehicles, lod=lod, **kwargs)


def _serve(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    token = args.token if args.token is not None else os.environ.get("VEGA_TOKEN") or None
    if token is not None and not token.strip():
        raise ValueError("--token is empty: give a non-empty token, or leave it out")
    warning = host_warning(args.host, token)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    app = build_app(args.region, args.vehicle, args.max_segments, chargers="2022" if args.paper else args.chargers,
                    plan_workers=args.plan_workers,
                    max_queued=args.max_queued, max_rss_mb=args.max_rss_mb, token=token)
    server = app.serve(args.host, args.port, verbose=False)
    prev_handlers = _stop_on_signals()
    try:  # from here on a Ctrl+C (even during the banner) stops the server threads
        host = "localhost" if args.host in ("127.0.0.1", "localhost") else args.host
        d = app.drawing
        print(f"VEGA explorer for {args.region!r}: {app.graph.n_nodes:,} nodes, network drawn with "
              f"{d.n_segments:,} of {d.lod.n_input:,} segments ({app.network_levels[0].n_segments:,} zoomed out), "
              f"{len(app.planners)} planner(s), "
              f"ready in {time.perf_counter() - t0:.1f} s")
        q = app.queue
        print(f"Plan queue: {q.workers} worker(s), up to {q.max_pending} waiting" +
              (f", refusing new plans above {q.max_rss_mb:,.0f} MB RSS" if q.max_rss_mb else "") +
              ("; access token required" if token else ""))
        if token:
            print(f"Access token required: enter it in the page, or open "
                  f"http://{host}:{server.get_port()}/?websocket=ws://{host}:{server.get_port()}/?token=<TOKEN>")
        notice = port_notice(args.port, server.get_port())
        if notice:
            print(notice, flush=True)
        print(f"Open http://{host}:{server.get_port()}  (Ctrl+C to stop)")
        while True:  # short sleeps: a signal the kernel hands to another thread only wakes this one when it
            time.sleep(SIGNAL_POLL_S)  # looks (a sleep of an hour then ignored SIGTERM/SIGINT for that hour)
    except KeyboardInterrupt:
        pass
    finally:
        clean = app.shutdown(server, timeout_s=SHUTDOWN_WAIT_S)
        for sig, handler in prev_handlers.items():
            signal.signal(sig, handler)
    if not clean:  # a planner kernel still compiling or searching (numba cannot be interrupted): do not wait
        print("stopped (a planner was still running: not waited for)", file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(0)  # the interpreter's exit would join those threads (30-60 s for a first compile)
    return 0


def _stop_on_signals() -> dict:
    """SIGINT and SIGTERM stop the server (raise KeyboardInterrupt in the main thread), also when the parent
    process started us with SIGINT ignored (background jobs of a non-interactive shell: Python then leaves
    Ctrl+C ignored and the server would never stop); a second signal during the (bounded) shutdown is
    ignored rather than breaking it. Returns the previous handlers."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    stopping = []

    def _stop(signum, frame):
        if stopping:  # a second signal while shutting down: the shutdown is bounded already
            return
        stopping.append(signum)
        raise KeyboardInterrupt

    return {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
