"""``vega train``: behaviour cloning + PPO with curriculum; every :class:`~vega_core.rl.ppo.Args` field is an option."""

from __future__ import annotations

import argparse
import ast
import inspect
import json
from dataclasses import MISSING, fields


def _field_docs() -> dict[str, str]:
    """Docstrings written under each :class:`Args` field (CleanRL / tyro convention)."""
    from vega_core.rl import args

    tree = ast.parse(inspect.getsource(args.Args))
    body = tree.body[0].body
    docs = {}
    for a, b in zip(body[:-1], body[1:], strict=True):
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
            docs[a.target.id] = str(b.value.value)
    return docs


def _help(doc: str, default) -> str:
    """The option's help: its field doc plus the default, unless the doc already names it or it is empty."""
    text = doc if default in ("", None) or "default" in doc else f"{doc} (default {default})"
    return text.replace("%", "%%")


def _bool(s: str) -> bool:
    if s.lower() in ("1", "true", "yes", "on"):
        return True
    if s.lower() in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true/false, got {s!r}")


def _int(s: str) -> int:
    try:
        return int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {s!r}") from None


def register(subparsers) -> None:
    from vega_core.io import finite_float
    from vega_core.rl.args import CONFIGS, Args

    p = subparsers.add_parser(
        "train", help="train the VEGA policy (behaviour cloning from the A* teacher, then masked PPO)",
        description="Phase A: behaviour cloning on teacher routes; Phase B: PPO with the 10-300 km curriculum "
                    "then long routes. Configs: realistic (the shipped assets/policy/vega_policy.pt: 24 library cars, "
                    "terrain, site power, drawn reserves on the US under the realistic defaults, fine-tuned from the "
                    "table2 policy; 45 min PPO time box), default (the paper's setting and Table II observation, one "
                    "car: 8 M PPO steps capped at 110 min, 79 min measured on one thread of a 2-core CPU; "
                    "assets/policy/vega_policy_table2.pt), quick (the same with a 13 min PPO time box; "
                    "assets/policy/vega_policy_quick.pt), tiny (seconds, for tests). Options override the config.")
    p.add_argument("--config", default="default", choices=list(CONFIGS), help="named preset (default: default)")
    docs = _field_docs()
    for f in fields(Args):
        if f.name == "config":
            continue
        typ = {"bool": _bool, "int": _int, "float": finite_float}.get(str(f.type), str)
        default = f.default if f.default is not MISSING else None
        if f.type == "bool" or f.type is bool:
            p.add_argument(f"--{f.name.replace('_', '-')}", dest=f.name, type=_bool, nargs="?", const=True,
                           default=None, help=_help(docs.get(f.name, ""), default))
        else:
            p.add_argument(f"--{f.name.replace('_', '-')}", dest=f.name, type=typ, default=None,
                           help=_help(docs.get(f.name, ""), default))
    p.set_defaults(func=_cmd_train)


def _check_outputs(args) -> None:
    """Before training: --out / --rrd / --checkpoint must be writable files, distinct, and not the --vehicle file."""
    from pathlib import Path

    from vega_core.io import check_not_input, check_output_path

    outs = [(f"--{k}", getattr(args, k, "")) for k in ("out", "rrd", "checkpoint")]
    outs = [(opt, v) for opt, v in outs if v]
    vehicle = getattr(args, "vehicle", None)
    vehicle_file = vehicle if vehicle and Path(str(vehicle)).is_file() else None
    for i, (opt, path) in enumerate(outs):
        check_output_path(path, opt)
        for other_opt, other in [("--vehicle", vehicle_file)] + outs[:i]:
            try:
                check_not_input(path, other)
            except ValueError:
                raise ValueError(f"{opt} {path!r} is the same file as {other_opt}: give different paths") from None


def _cmd_train(ns: argparse.Namespace) -> int:
    from vega_core.io import sanitize_json
    from vega_core.rl.ppo import Args, make_args, train

    over = {f.name: getattr(ns, f.name) for f in fields(Args) if f.name != "config"}
    args = make_args(ns.config, **over)
    _check_outputs(args)
    s = train(args)
    final = s["history"][-1] if s.get("history") else {}
    print(json.dumps(sanitize_json({"out": s["out"], "teacher": s.get("teacher"), "bc": s.get("bc"),
                                    "final": final, "global_step": s["global_step"],
                                    "wall_s": round(s["wall_s"], 1)}), indent=2, default=str, allow_nan=False))
    return 0
