"""Estimates over growing windows (every ``step_s`` up to ``max_s``), logged to a rerun recording + an SVG plot.

Recording layout (timeline ``window_s``, seconds of data used):
``pino/params/<name>`` one scalar series per parameter (Cd, Crr, m_kg, P_aux_w, eta, mu) and
``pino/fit/mae_w``, ``pino/fit/rmse_w``, ``pino/fit/r2`` for the battery-power fit on the window so far.
Each window contains all earlier data; its refinement warm-starts from the previous window's estimate, with
the prior centred on the operator's estimate of that window (re-centring the prior on the previous estimate
would let weakly identified parameters random-walk to a bound as windows accumulate).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import Progress

from vega_core.pino.estimate import RefineConfig, default_area, estimate_params
from vega_core.pino.logs import DriveLog
from vega_core.pino.space import PARAM_NAMES, to_unit


@dataclass
class ConvergenceConfig:
    """Attributes
    ----------
    step_s : float   window growth step, s
    min_s : float    first window, s (>= 120 s, the minimum for an estimate)
    max_s : float    last window, s (capped at the log length)
    """

    step_s: float = 30.0
    min_s: float = 120.0
    max_s: float = 900.0


def run_convergence(log: DriveLog, cfg: ConvergenceConfig | None = None, area_m2: float | None = None,
                    mass_kg: float | None = None, model=None, progress: bool = True) -> dict:
    """Estimates for windows ``[0, w)``, ``w = min_s, min_s + step_s, ... <= max_s``.

    Returns
    -------
    dict with ``window_s`` (list), ``params`` (name -> list), ``mae_w``, ``rmse_w``, ``r2`` (lists), ``settle_s``
    (per parameter: the first window after which the estimate stays within 5 % of the final one).
    """
    from vega_core.pino.train import load_operator

    cfg = cfg or ConvergenceConfig()
    if cfg.step_s <= 0 or cfg.min_s < 120.0:
        raise ValueError("convergence needs step_s > 0 and min_s >= 120 s")
    area = default_area(log, area_m2)
    model = model or load_operator()
    top = min(cfg.max_s, log.duration_s)
    if top < cfg.min_s:
        raise ValueError(f"{log.name}: log of {log.duration_s:.0f} s is shorter than the first window "
                         f"({cfg.min_s:.0f} s)")
    windows = np.arange(cfg.min_s, top + 1e-6, cfg.step_s)
    out = {"window_s": [], "params": {k: [] for k in PARAM_NAMES}, "mae_w": [], "rmse_w": [], "r2": []}
    z_prev = None
    with Progress(console=Console(stderr=True), disable=not progress) as bar:
        task = bar.add_task("convergence", total=len(windows))
        for w in windows:
            win = log.slice_time(0.0, float(w))
            est = estimate_params(win, model=model, area_m2=area, mass_kg=mass_kg, z_start=z_prev,
                                  refine_cfg=RefineConfig())
            z_prev = to_unit(est.theta)
            out["window_s"].append(float(w))
            for k, x in est.params.items():
                out["params"][k].append(x)
            out["mae_w"].append(est.fit["mae_w"])
            out["rmse_w"].append(est.fit["rmse_w"])
            out["r2"].append(est.fit["r2"])
            bar.advance(task)
    out["settle_s"] = {}
    for k, xs in out["params"].items():
        xs = np.asarray(xs)
        close = np.abs(xs / xs[-1] - 1.0) <= 0.05
        bad = np.flatnonzero(~close)
        out["settle_s"][k] = float(out["window_s"][bad[-1] + 1]) if bad.size else out["window_s"][0]
    return out


def write_rrd(res: dict, path: str | Path, app_id: str = "vega_pino_convergence") -> Path:
    """Log ``res`` from :func:`run_convergence` to a rerun ``.rrd`` file (one scalar series per parameter)."""
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(app_id)
    rec.save(str(path))
    for i, w in enumerate(res["window_s"]):
        rec.set_time("window_s", duration=float(w))
        for k in PARAM_NAMES:
            rec.log(f"pino/params/{k}", rr.Scalars(float(res["params"][k][i])))
        rec.log("pino/fit/mae_w", rr.Scalars(float(res["mae_w"][i])))
        rec.log("pino/fit/rmse_w", rr.Scalars(float(res["rmse_w"][i])))
        rec.log("pino/fit/r2", rr.Scalars(float(res["r2"][i])))
    rec.flush()
    rec.disconnect()
    return path


def write_svg(res: dict, path: str | Path) -> Path:
    """A small-multiples SVG: each parameter (and MAE) against window length, with the final value dashed."""
    path = Path(path)
    names = [*PARAM_NAMES, "mae_w"]
    series = {**res["params"], "mae_w": res["mae_w"]}
    w, h, cols = 300, 170, 4
    rows = (len(names) + cols - 1) // cols
    xs = np.asarray(res["window_s"]) / 60.0
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{cols * w}" height="{rows * h}" '
             'font-family="sans-serif" font-size="11">']
    for i, k in enumerate(names):
        ox, oy = (i % cols) * w, (i // cols) * h
        ys = np.asarray(series[k], dtype=float)
        lo, hi = float(ys.min()), float(ys.max())
        pad = max(1e-12, 0.1 * (hi - lo) if hi > lo else 0.05 * abs(hi) + 1e-9)
        lo, hi = lo - pad, hi + pad
        x0, x1 = xs.min(), max(xs.max(), xs.min() + 1e-9)

        def px(x, ox=ox, x0=x0, x1=x1):
            return ox + 45 + (x - x0) / (x1 - x0) * (w - 60)

        def py(y, oy=oy, lo=lo, hi=hi):
            return oy + h - 30 - (y - lo) / (hi - lo) * (h - 55)

        pts = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in zip(xs, ys, strict=True))
        parts += [f'<rect x="{ox + 45}" y="{oy + 25}" width="{w - 60}" height="{h - 55}" fill="none" stroke="#ccc"/>',
                  f'<text x="{ox + 45}" y="{oy + 18}">{k} (final {ys[-1]:.4g})</text>',
                  f'<line x1="{px(x0):.1f}" x2="{px(x1):.1f}" y1="{py(ys[-1]):.1f}" y2="{py(ys[-1]):.1f}" '
                  'stroke="#999" stroke-dasharray="4 3"/>',
                  f'<polyline points="{pts}" fill="none" stroke="#1f77b4" stroke-width="1.5"/>',
                  f'<text x="{ox + 45}" y="{oy + h - 12}">{x0:.1f}</text>',
                  f'<text x="{ox + w - 45}" y="{oy + h - 12}">{x1:.1f} min</text>',
                  f'<text x="{ox + 2}" y="{py(hi - pad):.1f}">{hi - pad:.3g}</text>',
                  f'<text x="{ox + 2}" y="{py(lo + pad):.1f}">{lo + pad:.3g}</text>']
    parts.append("</svg>")
    path.write_text("\n".join(parts))
    return path
