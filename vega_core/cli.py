"""The ``vega`` command line.

Subcommand groups are registered by the module that owns them, so the CLI stays thin:

=============  ==============================================  ==================================
group          what                                            module
=============  ==============================================  ==================================
``data``       fetch sources, build/inspect region graphs       :mod:`vega_core.data.cli`
``plan``       plan one trip with a planner                     :mod:`vega_core.planners.cli`
``bench``      benchmarks (planners, graph build/load, ...)     :mod:`vega_core.planners.cli`
``batch``      many trips x planners -> Parquet / CSV / JSONL   :mod:`vega_core.batch.cli`
``pino``       train / estimate / convergence of the PINO       :mod:`vega_core.pino.cli`
``train``      train the VEGA policy (BC + PPO)                 :mod:`vega_core.rl.cli`
``vehicles``   the vehicle library: build, list, show, validate :mod:`vega_core.vehicles.cli`
``energy``     the battery energy of a logged drive             :mod:`vega_core.drives.cli`
``serve``      the route explorer web app                       :mod:`vega_viz.cli`
=============  ==============================================  ==================================

Exit codes (one error path, in :func:`main`)
--------------------------------------------
0  success
1  the trip is infeasible (``vega plan``: no plan reaches the goal; the reason is printed)
2  bad input: a wrong option value, a missing/unreadable/invalid file, an output path that cannot be written
   or that is an input. One line ``vega: error: WHAT; WHAT TO DO`` on stderr.
3  internal error (a bug): one line, plus "re-run with VEGA_DEBUG=1 for the traceback".
130 interrupted (Ctrl-C)

``VEGA_DEBUG=1`` prints the full traceback for errors of kind 2 and 3.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

EXIT_CODES_HELP = """exit codes:
  0    ok
  1    infeasible trip (the reason is printed)
  2    bad input: an option value, a file or a path (the message says what to fix)
  3    internal error (re-run with VEGA_DEBUG=1 for the traceback)
  130  interrupted"""

#: modules exposing ``register(subparsers)``; each adds its own subcommands
COMMAND_MODULES = (
    "vega_core.data.cli",
    "vega_core.planners.cli",
    "vega_core.batch.cli",
    "vega_core.pino.cli",
    "vega_core.rl.cli",
    "vega_core.vehicles.cli",
    "vega_core.drives.cli",
    "vega_viz.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vega",
        description="VEGA: vehicle-adaptive, charge-aware EV route planning on real road graphs.",
        epilog="Run 'vega COMMAND --help' for the options of one command.\n"
               "Set VEGA_MIRROR to a local data folder to work offline.\n\n" + EXIT_CODES_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version="vega 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # that command group is not built yet
                continue
            raise
        mod.register(sub)
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _os_error_message(exc: OSError) -> str:
    """A one-line message for a file-system error, with what to do."""
    where = exc.filename if exc.filename is not None else ""
    if exc.filename2 is not None:
        where = f"{where} -> {exc.filename2}"
    what = exc.strerror or str(exc) or type(exc).__name__
    hint = {
        FileNotFoundError: "check the path",
        IsADirectoryError: "give a file path, not a folder",
        NotADirectoryError: "a part of the path is a file where a folder was expected; check the path "
                            "(and VEGA_CACHE / VEGA_DATA)",
        FileExistsError: "a file is in the way where a folder was expected; move it or point VEGA_CACHE / "
                         "VEGA_DATA elsewhere",
        PermissionError: "choose a path you may read/write, or fix its permissions",
    }.get(type(exc), "check the path, free disk space and permissions")
    return f"{what}: {where}; {hint}" if where else f"{what}; {hint}"


def _check_environment() -> None:
    """VEGA_CACHE / VEGA_DATA / VEGA_MIRROR, when set, must be folders (or not exist yet, for the first two)."""
    for var in ("VEGA_CACHE", "VEGA_DATA", "VEGA_MIRROR"):
        val = os.environ.get(var)
        if not val:
            continue
        p = os.path.expanduser(val)
        if os.path.exists(p) and not os.path.isdir(p):
            raise ValueError(f"{var}={val!r} is a file, not a folder: point {var} at a folder (or unset it)")


def _user_error(exc: BaseException) -> str | None:
    """The one-line message when ``exc`` is a problem with the user's input or environment, else None."""
    import gzip
    import json
    import pickle
    import zlib

    if isinstance(exc, json.JSONDecodeError):
        return f"invalid JSON ({exc}); fix the file or give a valid JSON file"
    if isinstance(exc, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({exc}); give a text file in UTF-8"
    if isinstance(exc, (gzip.BadGzipFile, EOFError, zlib.error)):
        return f"a compressed file is truncated or corrupt ({exc or type(exc).__name__}); fetch or copy it again"
    if isinstance(exc, pickle.UnpicklingError):
        return f"not a valid checkpoint/pickle file ({exc}); give a file written by vega"
    if isinstance(exc, OSError):
        return _os_error_message(exc)
    if isinstance(exc, ValueError):
        return str(exc) or type(exc).__name__
    try:  # a corrupt graph cache: the message says how to rebuild it
        from vega_core.graph.road_graph import GraphCacheError
    except ImportError:  # pragma: no cover
        return None
    if isinstance(exc, GraphCacheError):
        return str(exc)
    return None


def main(argv: list[str] | None = None) -> int:
    """Run one ``vega`` command; returns the exit code (see the module docstring)."""
    debug = os.environ.get("VEGA_DEBUG", "").strip().lower() not in ("", "0", "false", "no", "off")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a bad option (2, message already printed)
        code = exc.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_BAD_INPUT)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_OK
    try:
        _check_environment()
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("vega: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:  # the one error path
        msg = _user_error(exc)
        if debug:
            import traceback

            traceback.print_exc()
        if msg is not None:
            print(f"vega: error: {_one_line(msg)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        detail = _one_line(str(exc))
        print(f"vega: internal error: {type(exc).__name__}{': ' + detail if detail else ''}"
              + ("" if debug else "; re-run with VEGA_DEBUG=1 for the traceback"), file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
