"""How long ``vega --help`` and ``vega plan --help`` take in a fresh process, and which heavy modules they import.

Usage::

    .venv/bin/python benchmarks/bench_cli_startup.py [--runs 9] [--busy 4] [--out benchmarks/results/cli_startup.json]

Medians of ``--runs`` fresh processes (the machine is shared: the load average is recorded). Writes
``$VEGA_CACHE/runs/bench_cli_startup/cli_startup.json`` unless ``--out`` names the file. Target (issue 14):
``vega --help`` < 0.3 s, and neither command imports torch; issue 29: nor numpy, and measured under load too
(``--busy N`` runs N busy-looping processes during the measurement, so the load is ~N on top of the machine's).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

COMMANDS = {"vega --help": ["--help"], "vega plan --help": ["plan", "--help"], "vega train --help": ["train", "--help"],
            "vega batch --help": ["batch", "--help"]}
PROBE = ("import sys; from vega_core.cli import main\n"
         "try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
         "print('HEAVY', sorted(m for m in ('numpy', 'torch', 'numba', 'scipy', 'viser') if m in sys.modules))")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--busy", type=int, default=0, help="busy-looping processes during the measurement (load)")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_cli_startup/cli_startup.json)")
    a = ap.parse_args(argv)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(a.busy)]
    try:
        return _measure(a, busy)
    finally:
        for p in busy:
            p.kill()


def _measure(a, busy) -> int:
    from vega_core.paths import runs_dir

    out = Path(a.out) if a.out else runs_dir() / "bench_cli_startup" / "cli_startup.json"
    vega = Path(sys.executable).with_name("vega")
    if busy:
        time.sleep(20)  # let the load average rise to the busy loops
    res = {"loadavg_before": [round(x, 2) for x in os.getloadavg()], "cores": os.cpu_count(), "busy": len(busy),
           "commands": {}}
    for name, args in COMMANDS.items():
        times = []
        for _ in range(a.runs):
            t0 = time.perf_counter()
            subprocess.run([str(vega), *args], capture_output=True, check=True)
            times.append(time.perf_counter() - t0)
        probe = subprocess.run([sys.executable, "-c", PROBE.format(argv=args)], capture_output=True, text=True,
                               check=True).stdout
        heavy = next((line for line in probe.splitlines() if line.startswith("HEAVY")), "HEAVY ?")[6:]
        res["commands"][name] = {"median_s": round(statistics.median(times), 3), "min_s": round(min(times), 3),
                                 "max_s": round(max(times), 3), "heavy_imports": heavy}
        print(name, res["commands"][name], flush=True)
    res["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
