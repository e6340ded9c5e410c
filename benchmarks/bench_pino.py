"""PINO evaluation: synthetic recovery, Tesla time split, BMW i3 by trip, least-squares baseline, convergence.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_pino.py [--out FILE] [--quick]

Writes a JSON report (default ``$VEGA_CACHE/bench/bench_pino.json``) and prints a summary.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from vega_core.paths import cache_dir
from vega_core.pino.baseline import fit_metrics, least_squares_fit, log_power
from vega_core.pino.convergence import ConvergenceConfig, run_convergence
from vega_core.pino.estimate import estimate_params, identifiable
from vega_core.pino.logs import concat_logs, load_log
from vega_core.pino.space import PARAM_NAMES, as_dict
from vega_core.pino.synthetic import CARS, synthetic_drive
from vega_core.pino.train import (
    BMW_I3_AREA_M2,
    TESLA_AREA_M2,
    TESLA_SPLIT_S,
    bmw_files,
    bmw_split,
    load_operator,
    tesla_log,
)


def _rel(a: dict, b: dict) -> dict:
    return {k: (a[k] - b[k]) if k == "P_aux_w" else a[k] / b[k] - 1.0 for k in b}


def synthetic(model, seeds) -> dict:
    out = {}
    for car in CARS:
        area = CARS[car]["A_m2"]
        rows = []
        for seed in seeds:
            log = synthetic_drive(car, seed=seed)
            th = log.meta["theta"]
            truth, truth_id = as_dict(th), identifiable(th, area)
            t0 = time.time()
            free = estimate_params(log, model=model, area_m2=area)
            t_est = time.time() - t0
            anch = estimate_params(log, model=model, area_m2=area, mass_kg=float(th[2]))
            ls = least_squares_fit(log, area)
            rows.append({
                "seed": seed, "estimate_s": t_est,
                "raw_err": _rel(as_dict(free.theta_raw), truth), "free_err": _rel(free.params, truth),
                "anchored_err": _rel(anch.params, truth), "ls_err": _rel(ls["params"], truth),
                "free_ident_err": _rel(free.identifiable(), truth_id),
                "ls_ident_err": _rel(identifiable(ls["theta"], area), truth_id),
            })
        worst = {key: {k: float(np.max(np.abs([r[key][k] for r in rows]))) for k in rows[0][key]}
                 for key in ("raw_err", "free_err", "anchored_err", "ls_err", "free_ident_err", "ls_ident_err")}
        out[car] = {"truth": as_dict(np.array([CARS[car][k] for k in PARAM_NAMES])), "worst_abs_err": worst,
                    "rows": rows}
    return out


def tesla(model) -> dict:
    res = {}
    for accel in ("derived", "measured"):
        lg = load_log(tesla_log_path(), accel=accel)
        tr, te = lg.slice_time(0, TESLA_SPLIT_S), lg.slice_time(TESLA_SPLIT_S, 1e9)
        est = estimate_params(tr, model=model, area_m2=TESLA_AREA_M2)
        ls = least_squares_fit(tr, TESLA_AREA_M2)

        def ev(theta, te=te):
            return fit_metrics(log_power(theta, te, TESLA_AREA_M2), te.p_bat_w, te.valid)

        res[accel] = {"pino": {"params": est.params, "fit_train": est.fit, "fit_test": ev(est.theta)},
                      "pino_raw": {"params": as_dict(est.theta_raw), "fit_train": est.fit_raw,
                                   "fit_test": ev(est.theta_raw)},
                      "least_squares": {"params": ls["params"], "fit_train": ls["fit"], "fit_test": ev(ls["theta"])}}
    return res


def tesla_log_path() -> Path:
    from vega_core.pino.train import data_root

    return data_root() / "driving" / "tesla_model3" / "Tesla3_full.csv"


def bmw(model, max_trips: int | None, hvac: str = "keep") -> dict:
    train_f, test_f = bmw_split(bmw_files())
    if max_trips:
        train_f, test_f = train_f[:max_trips], test_f[: max(1, max_trips // 3)]
    tr = concat_logs([load_log(f, hvac=hvac) for f in train_f], name="bmw-train")
    te_logs = [load_log(f, hvac=hvac) for f in test_f]
    t0 = time.time()
    est = estimate_params(tr, model=model, area_m2=BMW_I3_AREA_M2)
    t_est = time.time() - t0
    ls = least_squares_fit(tr, BMW_I3_AREA_M2)

    def ev(theta):
        pred = np.concatenate([log_power(theta, lg, BMW_I3_AREA_M2) for lg in te_logs])
        return fit_metrics(pred, np.concatenate([lg.p_bat_w for lg in te_logs]),
                           np.concatenate([lg.valid for lg in te_logs]))

    per_trip = {lg.name: fit_metrics(log_power(est.theta, lg, BMW_I3_AREA_M2), lg.p_bat_w, lg.valid)
                for lg in te_logs}
    return {"train_trips": [f.name for f in train_f], "test_trips": [f.name for f in test_f],
            "estimate_s": t_est,
            "pino": {"params": est.params, "fit_train": est.fit, "fit_test": ev(est.theta)},
            "pino_raw": {"params": as_dict(est.theta_raw), "fit_test": ev(est.theta_raw)},
            "least_squares": {"params": ls["params"], "fit_train": ls["fit"], "fit_test": ev(ls["theta"])},
            "pino_per_test_trip": per_trip}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=str(cache_dir() / "bench" / "bench_pino.json"))
    ap.add_argument("--quick", action="store_true", help="fewer seeds and trips")
    args = ap.parse_args()
    torch.set_num_threads(1)
    model = load_operator()
    t0 = time.time()
    seeds = range(90_001, 90_003) if args.quick else range(90_001, 90_006)
    report = {"synthetic": synthetic(model, list(seeds)), "tesla": tesla(model),
              "bmw": bmw(model, 6 if args.quick else None),
              "bmw_hvac_subtracted": bmw(model, 6 if args.quick else None, hvac="subtract")}
    conv = run_convergence(tesla_log(), ConvergenceConfig(step_s=30.0, max_s=900.0), model=model, progress=False)
    report["tesla_convergence"] = {"settle_s": conv["settle_s"], "final": {k: v[-1] for k, v in conv["params"].items()},
                                   "window_s": conv["window_s"], "params": conv["params"], "mae_w": conv["mae_w"]}
    report["total_s"] = time.time() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    for car, r in report["synthetic"].items():
        print(car, {k: {p: round(x, 4) for p, x in v.items()} for k, v in r["worst_abs_err"].items()})
    for k, r in report["tesla"].items():
        print("tesla", k, {m: (round(x["fit_test"]["mae_w"]), round(x["fit_test"]["r2"], 4)) for m, x in r.items()})
    for key in ("bmw", "bmw_hvac_subtracted"):
        b = report[key]
        print(key, {m: (round(b[m]["fit_test"]["mae_w"]), round(b[m]["fit_test"]["r2"], 4))
                    for m in ("pino", "pino_raw", "least_squares")}, b["pino"]["params"])
    print("settle", report["tesla_convergence"]["settle_s"])
    print(f"wrote {out} in {report['total_s']:.0f} s")


if __name__ == "__main__":
    main()
