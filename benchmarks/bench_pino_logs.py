"""Big drive logs: ``vega pino estimate`` on a ~200 MB CSV made from the real Tesla Model 3 log.

The real log (``driving/tesla_model3/Tesla3_full.csv`` in the mirror, 957 s at 10 Hz) is repeated end to end
with shifted time stamps (each copy starts 0.1 s after the previous one ends) into a temporary CSV of about
``--mb`` MB. ``vega pino estimate --csv BIG --json`` runs in a child process (``vega_core.cli.main``: load, resample,
operator, refinement, fit), which reports its phase times and its peak resident memory (``ru_maxrss``). Targets (issue 16): < 60 s and
< 1 GB for 200 MB. The load average is recorded before and after, since the CPU is shared.

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_pino_logs.py                # prints JSON
    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_pino_logs.py --out benchmarks/results/pino_logs

``--out STEM`` writes ``STEM.json`` and ``STEM.md``; without it nothing is written but the temporary CSV.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 60.0
TARGET_RSS_MB = 1024.0
TESLA = Path("driving") / "tesla_model3" / "Tesla3_full.csv"


def make_big_csv(src: Path, dst: Path, target_mb: float) -> dict:
    """Repeat the rows of ``src`` (Tesla format) with shifted ``Time`` until ``dst`` holds ~``target_mb`` MB."""
    lines = src.read_text().splitlines()
    header, body = lines[0], [ln for ln in lines[1:] if ln.strip()]
    cols = header.split(",")
    ti = cols.index("Time")
    split = [ln.split(",") for ln in body]
    times = [float(r[ti]) for r in split]
    step = times[1] - times[0]
    period = times[-1] - times[0] + step
    pre = [",".join(r[:ti]) + ("," if ti else "") for r in split]
    post = [("," if ti < len(r) - 1 else "") + ",".join(r[ti + 1:]) for r in split]
    target = int(target_mb * 1e6)
    size = copies = 0
    with open(dst, "w") as f:
        f.write(header + "\n")
        size += len(header) + 1
        while size < target:
            off = copies * period
            chunk = "".join(f"{a}{t + off:.1f}{b}\n" for a, t, b in zip(pre, times, post, strict=True))
            f.write(chunk)
            size += len(chunk)
            copies += 1
    return {"copies": copies, "rows": copies * len(body), "bytes": dst.stat().st_size,
            "logged_time_h": copies * period / 3600.0}


def child(csv: str) -> None:
    """Run ``vega pino estimate --csv CSV --json`` (the CLI code path, in this process) and print its phase
    times, peak RSS and result as one JSON line."""
    import contextlib
    import io

    t0 = time.perf_counter()
    import vega_core.pino.estimate as est_mod
    import vega_core.pino.logs as logs_mod
    from vega_core.cli import main

    phases: dict[str, float] = {"import_s": time.perf_counter() - t0}

    def timed(mod, name: str, key: str):
        fn = getattr(mod, name)

        def wrapper(*a, **k):
            t = time.perf_counter()
            r = fn(*a, **k)
            phases[key] = time.perf_counter() - t
            phases[f"peak_rss_after_{key[:-2]}_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
            return r

        setattr(mod, name, wrapper)

    timed(logs_mod, "load_log", "load_s")  # the CLI imports these at call time, so it gets the wrappers
    timed(est_mod, "estimate_params", "estimate_s")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["pino", "estimate", "--csv", csv, "--json"])
    if rc != 0:
        raise SystemExit(f"vega pino estimate exited {rc}")
    out = json.loads(buf.getvalue())
    print(json.dumps({**phases, "total_s": time.perf_counter() - t0,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                      "params": {k: out["params"][k] for k in ("Cd", "Crr", "m_kg", "P_aux_w", "eta", "mu")},
                      "fit": out["fit"], "log": out["log"]}))


def run(mb: float, keep: str | None) -> dict:
    from vega_core.pino.train import data_root

    src = data_root() / TESLA
    with tempfile.TemporaryDirectory(prefix="vega-bench-pino-") as tmp:
        big = Path(keep) if keep else Path(tmp) / "tesla_big.csv"
        t = time.perf_counter()
        info = make_big_csv(src, big, mb)
        info["make_s"] = time.perf_counter() - t
        load_before = os.getloadavg()
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, __file__, "--child", str(big)], capture_output=True, text=True,
                              env={**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "2")})
        wall = time.perf_counter() - t
        load_after = os.getloadavg()
        if proc.returncode != 0:
            raise SystemExit(f"child failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
        res = json.loads(proc.stdout.strip().splitlines()[-1])
    ok = wall < TARGET_S and res["peak_rss_mb"] < TARGET_RSS_MB
    return {"benchmark": "pino_logs", "source": str(TESLA), "csv": info, "wall_s": wall, **res,
            "targets": {"wall_s": TARGET_S, "peak_rss_mb": TARGET_RSS_MB}, "meets_targets": ok,
            "load_avg_before": list(load_before), "load_avg_after": list(load_after),
            "cpu_count": os.cpu_count(), "python": platform.python_version(), "machine": platform.machine(),
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def markdown(r: dict) -> str:
    c = r["csv"]
    p = r["params"]
    return "\n".join([
        "# PINO on a big drive log (`benchmarks/bench_pino_logs.py`)", "",
        f"CSV: {c['bytes'] / 1e6:.0f} MB, {c['rows']:,} rows = {c['copies']} time-shifted copies of the real "
        f"Tesla Model 3 log ({c['logged_time_h']:.0f} h logged); grid {r['log']['duration_s'] * 10:,.0f} samples "
        f"(10 Hz), refinement on {r['log'].get('refine_samples', 'all')} of them.", "",
        "| phase | value |", "|---|---|",
        f"| wall time, whole child process | {r['wall_s']:.1f} s (target < {r['targets']['wall_s']:.0f} s) |",
        f"| imports | {r['import_s']:.1f} s |",
        f"| load + resample | {r['load_s']:.1f} s |",
        f"| estimate (operator + refinement + fit) | {r['estimate_s']:.1f} s |",
        f"| peak RSS after load + resample | {r['peak_rss_after_load_mb']:.0f} MB |",
        f"| peak RSS | {r['peak_rss_mb']:.0f} MB (target < {r['targets']['peak_rss_mb']:.0f} MB) |",
        f"| meets targets | {r['meets_targets']} |",
        f"| load average before / after (1, 5, 15 min) | {', '.join(f'{x:.2f}' for x in r['load_avg_before'])}"
        f" / {', '.join(f'{x:.2f}' for x in r['load_avg_after'])} on {r['cpu_count']} CPUs |", "",
        "Estimate: " + ", ".join(f"{k} {v:.4g}" for k, v in p.items())
        + f"; fit R^2 {r['fit']['r2']:.4f}, MAE {r['fit']['mae_w'] / 1000:.3f} kW.", ""])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mb", type=float, default=200.0, help="size of the generated CSV, MB")
    ap.add_argument("--out", default=None, help="write OUT.json and OUT.md (e.g. benchmarks/results/pino_logs)")
    ap.add_argument("--keep-csv", default=None, help="write the generated CSV here instead of a temp dir")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child)
        return 0
    r = run(args.mb, args.keep_csv)
    print(json.dumps(r, indent=1))
    if args.out:
        stem = Path(args.out)
        stem.with_suffix(".json").write_text(json.dumps(r, indent=1) + "\n")
        stem.with_suffix(".md").write_text(markdown(r))
        print(f"wrote {stem.with_suffix('.json')} and {stem.with_suffix('.md')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
