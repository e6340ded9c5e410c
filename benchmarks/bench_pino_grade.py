"""PINO with and without the road grade on the real BMW i3 trips (issue 11).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_pino_grade.py [--out benchmarks/results/pino_grade]
        [--quick]

Protocol (as ``benchmarks/bench_pino.py``): BMW i3 trips split by trip (``train.bmw_split``: every 4th trip in name
order is a test trip), the parameters estimated on the concatenated training trips (PINO: shipped operator +
refinement; and plain least squares of the same equation), the battery-power fit reported on the held-out test
trips. Each configuration is run twice on the same samples: ``flat`` (elevation ignored, sin(alpha) = 0, the
paper) and ``grade`` (sin(alpha) from elevation smoothed over 200 m of distance, the default), with the logged
HVAC power kept in the battery power (``hvac keep``, the default) and subtracted (``hvac subtract``: the
heater transients, which no constant P_aux follows, removed, so that the grade's effect is less buried).
Reported per configuration: pooled test MAE / RMSE / R^2 (kW), the same on the hilly samples only
(|sin(alpha)| >= 2 %, the same samples for both variants), per-trip R^2, and the trip-energy error (|mean
predicted - mean measured power| / mean measured, per test trip). A sensitivity over the smoothing length
(100 / 400 m) is added for PINO with ``hvac keep``, and a check of the grade term itself: the residual of
the *flat* least-squares fit (hvac subtract) on the test trips regressed on the grade term alone,
``m g v sin(alpha) / eta`` with the flat fit's m and eta, at time shifts of -10..10 s (a coefficient near 1 at
zero shift says the elevation-derived grade explains what the flat model misses, in size and in time).

``--out STEM`` writes ``STEM.json`` and ``STEM.md``; without it nothing is written (the summary is printed).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from vega_core.pino.baseline import fit_metrics, least_squares_fit, log_power
from vega_core.pino.estimate import estimate_params
from vega_core.pino.logs import concat_logs, load_log
from vega_core.pino.train import BMW_I3_AREA_M2, bmw_files, bmw_split, load_operator

HILLY_SIN = 0.02  #: samples with |sin(alpha)| at least this count as hilly


def _metrics(theta, logs, hilly) -> dict:
    pred = [log_power(theta, lg, BMW_I3_AREA_M2) for lg in logs]
    data = np.concatenate([lg.p_bat_w for lg in logs])
    valid = np.concatenate([lg.valid for lg in logs])
    pooled = fit_metrics(np.concatenate(pred), data, valid)
    hill = fit_metrics(np.concatenate(pred), data, valid & np.concatenate(hilly))
    trip_r2 = [fit_metrics(p, lg.p_bat_w, lg.valid)["r2"] for p, lg in zip(pred, logs, strict=True)]
    energy = [abs(p[lg.valid].mean() - lg.p_bat_w[lg.valid].mean()) / lg.p_bat_w[lg.valid].mean()
              for p, lg in zip(pred, logs, strict=True)]
    return {"mae_kw": pooled["mae_w"] / 1e3, "rmse_kw": pooled["rmse_w"] / 1e3, "r2": pooled["r2"],
            "n": pooled["n"], "hilly_mae_kw": hill["mae_w"] / 1e3, "hilly_r2": hill["r2"], "hilly_n": hill["n"],
            "trip_r2_min": float(np.min(trip_r2)), "trip_r2_median": float(np.median(trip_r2)),
            "trip_energy_err_pct_mean": 100 * float(np.mean(energy)),
            "trip_energy_err_pct_max": 100 * float(np.max(energy))}


def run(model, train_f, test_f, use_grade: bool, hvac: str, smooth_m: float, hilly, with_ls: bool) -> dict:
    def load(f):
        return load_log(f, use_grade=use_grade, hvac=hvac, grade_smooth_m=smooth_m)

    tr = concat_logs([load(f) for f in train_f], name="bmw-train")
    te = [load(f) for f in test_f]
    t0 = time.time()
    est = estimate_params(tr, model=model, area_m2=BMW_I3_AREA_M2)
    out = {"use_grade": use_grade, "hvac": hvac, "grade_smooth_m": smooth_m, "fit_grade": est.grade,
           "estimate_s": time.time() - t0, "pino": {"params": est.params, "test": _metrics(est.theta, te, hilly),
                                                    "train_r2": est.fit["r2"]}}
    if with_ls:
        ls = least_squares_fit(tr, BMW_I3_AREA_M2)
        out["least_squares"] = {"params": ls["params"], "test": _metrics(ls["theta"], te, hilly),
                                "train_r2": ls["fit"]["r2"], "theta": ls["theta"].tolist()}
    return out


def grade_regression(theta, flat_logs, graded_logs, lags_s=range(-10, 11)) -> dict:
    """Least-squares coefficient and correlation of the flat fit's residual on ``m g v sin(alpha) / eta``."""
    m, eta = float(theta[2]), float(theta[4])
    out = {}
    for lag in lags_s:
        xs, ys = [], []
        for f, g in zip(flat_logs, graded_logs, strict=True):
            if not g.has_grade:
                continue
            r = g.p_bat_w - log_power(theta, f, BMW_I3_AREA_M2)
            x = m * 9.81 * g.v_ms * g.grade / eta
            k = int(round(lag * g.rate_hz))
            ok = g.valid.copy()
            x = np.roll(x, k)
            if k > 0:
                ok[:k] = False
            elif k < 0:
                ok[k:] = False
            xs.append(x[ok])
            ys.append(r[ok])
        x, y = np.concatenate(xs), np.concatenate(ys)
        out[lag] = {"coef": float(x @ y / (x @ x)), "corr": float(np.corrcoef(x, y)[0, 1])}
    best = max(out, key=lambda k: out[k]["corr"])
    return {"lag0": out[0], "best_lag_s": best, "best": out[best], "by_lag_s": out}


def grade_stats(files) -> dict:
    out = {}
    for f in files:
        lg = load_log(f)
        if not lg.has_grade:
            out[lg.name] = {"grade": False, "why": lg.meta.get("grade_off")}
            continue
        ds = lg.v_ms / lg.rate_hz
        rise = lg.grade * ds
        out[lg.name] = {"grade": True, "km": float(ds.sum() / 1e3), "climb_m": float(rise[rise > 0].sum()),
                        "descent_m": float(-rise[rise < 0].sum()), "net_m": float(rise.sum()),
                        "logged_net_m": float(lg.elev_m[-1] - lg.elev_m[0]),
                        "max_abs_sin_pct": 100 * float(np.abs(lg.grade).max()),
                        "elev_jumps": lg.meta.get("elev_jumps", 0), "elev_jumps_m": lg.meta.get("elev_jumps_m", 0.0),
                        "hilly_share_pct": 100 * float(np.mean(np.abs(lg.grade) >= HILLY_SIN))}
    return out


def markdown(r: dict) -> str:
    lines = ["# PINO with and without road grade, BMW i3 (`benchmarks/bench_pino_grade.py`)", "",
             f"{len(r['train_trips'])} training trips (concatenated), {len(r['test_trips'])} held-out test trips "
             f"({', '.join(t.split('.')[0] for t in r['test_trips'])}); {r['test_samples']:,} test samples at "
             f"10 Hz, {r['hilly_samples']:,} of them hilly (|sin α| ≥ {100 * HILLY_SIN:.0f} %). Grade: elevation "
             "smoothed over 200 m of distance (`vega_core/pino/logs.py`, *Road grade*). Power in kW, fit on the "
             "test trips.", "",
             "| hvac | method | road | fit.grade | MAE | RMSE | R² | hilly MAE | hilly R² | trip R² min / median "
             "| trip energy err. mean / max (%) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in r["configs"]:
        if c["grade_smooth_m"] != 200.0:
            continue
        for meth in ("pino", "least_squares"):
            if meth not in c:
                continue
            m = c[meth]["test"]
            lines.append(f"| {c['hvac']} | {meth.replace('_', ' ')} | {'grade' if c['use_grade'] else 'flat'} | "
                         f"{str(c['fit_grade']).lower()} | {m['mae_kw']:.3f} | {m['rmse_kw']:.3f} | {m['r2']:.4f} | "
                         f"{m['hilly_mae_kw']:.3f} | {m['hilly_r2']:.4f} | {m['trip_r2_min']:.3f} / "
                         f"{m['trip_r2_median']:.3f} | {m['trip_energy_err_pct_mean']:.1f} / "
                         f"{m['trip_energy_err_pct_max']:.1f} |")
    lines += ["", "PINO parameters (hvac keep):", "", "| road | Cd | Crr | m (kg) | P_aux (W) | η | μ |",
              "|---|---|---|---|---|---|---|"]
    for c in r["configs"]:
        if c["hvac"] == "keep" and c["grade_smooth_m"] == 200.0:
            p = c["pino"]["params"]
            lines.append(f"| {'grade' if c['use_grade'] else 'flat'} | {p['Cd']:.3f} | {p['Crr']:.4f} | "
                         f"{p['m_kg']:.0f} | {p['P_aux_w']:.0f} | {p['eta']:.3f} | {p['mu']:.3f} |")
    sens = [c for c in r["configs"] if c["use_grade"] and c["hvac"] == "keep"]
    if len(sens) > 1:
        lines += ["", "Smoothing length (PINO, hvac keep, grade):", "",
                  "| smoothing (m) | MAE | R² | hilly MAE | hilly R² |", "|---|---|---|---|---|"]
        for c in sorted(sens, key=lambda c: c["grade_smooth_m"]):
            m = c["pino"]["test"]
            lines.append(f"| {c['grade_smooth_m']:.0f} | {m['mae_kw']:.3f} | {m['r2']:.4f} | "
                         f"{m['hilly_mae_kw']:.3f} | {m['hilly_r2']:.4f} |")
    if "grade_term_regression" in r:
        gr = r["grade_term_regression"]
        lines += ["", "Grade term check (flat least-squares fit, hvac subtract, test trips): its residual regressed on "
                  f"m g v sin α / η gives a coefficient {gr['lag0']['coef']:.2f} (ideal 1) at zero shift, "
                  f"correlation {gr['lag0']['corr']:.3f}; the best shift is {gr['best_lag_s']} s "
                  f"(coefficient {gr['best']['coef']:.2f}, correlation {gr['best']['corr']:.3f})."]
    g = [s for s in r["grade_stats"].values() if s["grade"]]
    lines += ["", f"Grade per trip ({len(g)} of {len(r['grade_stats'])} trips have a usable elevation): climb "
              f"{np.median([s['climb_m'] for s in g]):.0f} m median per trip, max |sin α| "
              f"{np.median([s['max_abs_sin_pct'] for s in g]):.1f} % median "
              f"({max(s['max_abs_sin_pct'] for s in g):.1f} % max), hilly share "
              f"{np.median([s['hilly_share_pct'] for s in g]):.0f} % median; elevation sensor jumps taken out "
              f"on {sum(s['elev_jumps'] > 0 for s in g)} trips ({sum(s['elev_jumps'] for s in g)} jumps, "
              f"{sum(s['elev_jumps_m'] for s in g):.0f} m in all).", "", f"Total time {r['total_s']:.0f} s (2-core shared CPU).", ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=None, help="write OUT.json and OUT.md (e.g. benchmarks/results/pino_grade)")
    ap.add_argument("--quick", action="store_true", help="6 training and 3 test trips, no sensitivity")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.time()
    model = load_operator()
    train_f, test_f = bmw_split(bmw_files())
    if args.quick:
        train_f, test_f = train_f[:6], test_f[:3]
    graded = [load_log(f) for f in test_f]
    hilly = [np.abs(lg.grade) >= HILLY_SIN if lg.has_grade else np.zeros(len(lg), bool) for lg in graded]
    configs = []
    for hvac in ("keep", "subtract"):
        for use_grade in (False, True):
            configs.append(run(model, train_f, test_f, use_grade, hvac, 200.0, hilly, with_ls=True))
            print(hvac, "grade" if use_grade else "flat", {k: round(v, 4) for k, v in configs[-1]["pino"]["test"].items()
                                                           if isinstance(v, float)}, file=sys.stderr)
    if not args.quick:
        for smooth in (100.0, 400.0):
            configs.append(run(model, train_f, test_f, True, "keep", smooth, hilly, with_ls=False))
    r = {"train_trips": [f.name for f in train_f], "test_trips": [f.name for f in test_f],
         "test_samples": int(sum(lg.valid.sum() for lg in graded)),
         "hilly_samples": int(sum((h & lg.valid).sum() for h, lg in zip(hilly, graded, strict=True))),
         "configs": configs, "grade_stats": grade_stats(train_f + test_f)}
    flat_sub = next(c for c in configs if c["hvac"] == "subtract" and not c["use_grade"])
    r["grade_term_regression"] = grade_regression(
        np.array(flat_sub["least_squares"]["theta"]), [load_log(f, use_grade=False, hvac="subtract") for f in test_f],
        [load_log(f, hvac="subtract") for f in test_f])
    r["total_s"] = time.time() - t0
    md = markdown(r)
    print(md)
    if args.out:
        stem = Path(args.out)
        stem.parent.mkdir(parents=True, exist_ok=True)
        stem.with_suffix(".json").write_text(json.dumps(r, indent=1) + "\n")
        stem.with_suffix(".md").write_text(md)
        print(f"wrote {stem.with_suffix('.json')} and {stem.with_suffix('.md')}", file=sys.stderr)


if __name__ == "__main__":
    main()
