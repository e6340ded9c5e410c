"""The ``vega`` command line.

Subcommand groups are registered by the module that owns them, so the CLI stays thin:

=============  ==============================================  ==================================
group          what                                            module
=============  ==============================================  ==================================
``data``       fetch sources, build/inspect region graphs       :mod:`vega_core.data.cli`
``plan``       plan one trip with a planner                     :mod:`vega_core.planners.cli`
``bench``      benchmarks (planners, graph build/load, ...)     :mod:`vega_core.planners.cli`
``pino``       train / estimate / convergence of the PINO       :mod:`vega_core.pino.cli`
``train``      train the VEGA policy (BC + PPO)                 :mod:`vega_core.rl.cli`
``serve``      the route explorer web app                       :mod:`vega_viz.cli`
=============  ==============================================  ==================================
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: modules exposing ``register(subparsers)``; each adds its own subcommands
COMMAND_MODULES = (
    "vega_core.data.cli",
    "vega_core.planners.cli",
    "vega_core.pino.cli",
    "vega_core.rl.cli",
    "vega_viz.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vega",
        description="VEGA: vehicle-adaptive, charge-aware EV route planning on real road graphs.",
        epilog="Run 'vega COMMAND --help' for the options of one command. "
               "Set VEGA_MIRROR to a local data folder to work offline.",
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


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"vega: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vega: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
