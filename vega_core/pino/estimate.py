"""Estimate a car's parameters from one drive window: operator (initial estimate) + physics refinement.

1. The trained operator maps the (1 Hz block-averaged) window to z0 (unit coordinates) -> ``raw``.
2. Refinement (test-time optimisation of the SAME hybrid loss on that window at full rate, with the grade term
   when the log has a road grade: ``Estimate.grade``, ``fit.grade`` in the vehicle JSON): L-BFGS on the
   logits, minimising data + lambda_phys energy residual + range prior + ``w_prior`` * ||(z - z_ref) / sigma||^2
   with z_ref = z0 (a convergence run warm-starts from the previous window). The prior only decides the
   directions the data cannot see (the exact m/eta/Cd/mu scaling, weak Cd-vs-Crr split in slow traffic).
3. Optional ``mass_kg`` anchor (a known vehicle mass, e.g. curb mass + occupants): m is fixed and the other
   five parameters become fully identifiable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from vega_core.pino.baseline import fit_metrics, log_power
from vega_core.pino.logs import DriveLog, check_window
from vega_core.pino.losses import P_SCALE_W, HybridLoss
from vega_core.pino.operator import ParamOperator, operator_accel
from vega_core.pino.space import PARAM_NAMES, PARAM_RANGES, as_dict, from_unit, to_unit

#: per-format defaults: frontal area A (m^2) and usable battery capacity (kWh)
SOURCE_DEFAULTS: dict[str, dict[str, float]] = {
    "tesla": {"A_m2": 2.22, "battery_kwh": 75.0},  # Model 3 LR (NREL FASTSim area; paper Sec. V-A)
    "bmw": {"A_m2": 2.38, "battery_kwh": 18.8},  # BMW i3 60 Ah (usable)
}
OPERATOR_DECIM = 10  #: the operator sees 10 Hz logs block-averaged to 1 Hz
#: longest operator input (samples after decimation, ~28 h at 1 Hz); longer logs are fed in consecutive pieces
#: of this length and the estimates averaged (weighted by valid samples), so memory stays bounded
OPERATOR_MAX_LEN = 100_000
#: logs up to this many samples (~17 h at 10 Hz: every log in the mirror, even the 35 BMW training trips
#: joined, 459k) are refined on every sample; longer ones on an evenly strided subset of at most this many.
#: The loss is a mean over samples, so the subset has the same minimiser up to sampling noise, at bounded time
#: and memory (600k samples: ~11 s on one shared core).
MAX_REFINE_SAMPLES = 600_000
#: battery-power fits of longer logs are computed in pieces of this many samples (bounded temporaries)
FIT_CHUNK = 1_000_000
#: torch intra-op threads while estimating. The work is elementwise float64 on <= a few 100k samples, where a
#: second thread gains little on an idle machine and costs a lot on a busy one: refining 99k samples took 2.5 s
#: with 1 thread and 54 s with 2 (2-core shared CPU, load ~3). Logs under ~32k samples run on one thread anyway.
ESTIMATE_THREADS = 1
#: an estimate whose battery-power fit on its own window is below this R^2 is not a usable vehicle
MIN_FIT_R2 = 0.5


@dataclass
class RefineConfig:
    """Physics refinement settings.

    Attributes
    ----------
    max_iter : int        L-BFGS iterations per pass
    w_prior : float|None  weight of the prior towards the reference (operator) estimate; None = adaptive
                          (Gaussian posterior): ``w = (MSE / P_SCALE^2) / N_eff`` from a first, nearly
                          unregularised pass, ``N_eff = N / tau`` with ``tau`` the integrated autocorrelation
                          time of its residuals (white noise: tau ~ 1; real logs with lag: tau ~ 15)
    sigma : float         prior width in unit coordinates
    w_phys : float        lambda of the energy-balance residual
    tau_max_s : float     cap on the residual autocorrelation time, s: slower residual structure (heater
                          cycles, grade errors over long trips) is model mismatch, not missing information,
                          and must not hand the decision to the prior
    """

    max_iter: int = 150
    w_prior: float | None = None
    sigma: float = 0.1
    w_phys: float = 0.5
    tau_max_s: float = 3.0

#: prior weight of the first pass of the adaptive refinement (only breaks the exact degeneracy)
W_PRIOR_FIRST_PASS = 1e-8


def autocorr_time(r: np.ndarray, cut: float = 0.05) -> float:
    """Integrated autocorrelation time of ``r`` (samples): ``1 + 2 sum_k rho_k`` until rho drops below ``cut``."""
    r = np.asarray(r, dtype=np.float64) - np.mean(r)
    n = r.size
    if n < 4 or not np.any(r):
        return 1.0
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n]
    ac = ac / ac[0]
    below = np.flatnonzero(ac < cut)
    k = int(below[0]) if below.size else n
    return float(max(1.0, 1.0 + 2.0 * ac[1:k].sum()))


@dataclass
class Estimate:
    """Result of :func:`estimate_params`.

    Attributes
    ----------
    theta : np.ndarray (6,)      refined parameters (SI), order :data:`PARAM_NAMES`
    theta_raw : np.ndarray (6,)  raw operator output
    area_m2 : float              frontal area used (fixed)
    fit : dict                   battery-power fit of ``theta`` on the window (mae_w, rmse_w, r2, n)
    fit_raw : dict               the same for ``theta_raw``
    mass_anchor_kg : float | None  fixed mass, when given
    grade : bool                 whether the physics (loss and fit) used the road grade from the log's elevation
                                 (False: flat road, sin(alpha) = 0, the paper)
    """

    theta: np.ndarray
    theta_raw: np.ndarray
    area_m2: float
    fit: dict
    fit_raw: dict
    mass_anchor_kg: float | None = None
    extra: dict = field(default_factory=dict)
    grade: bool = False

    @property
    def params(self) -> dict[str, float]:
        return as_dict(self.theta)

    def identifiable(self) -> dict[str, float]:
        """The combinations power data determines: Cd*A/eta, Crr, m/eta, mu*m, P_aux."""
        return identifiable(self.theta, self.area_m2)


def identifiable(theta: np.ndarray, area_m2: float) -> dict[str, float]:
    """Cd*A/eta (m^2), Crr, m/eta (kg), mu*m (kg), P_aux (W) of ``theta`` (6,)."""
    cd, crr, m, paux, eta, mu = (float(x) for x in theta)
    return {"CdA_over_eta_m2": cd * area_m2 / eta, "Crr": crr, "m_over_eta_kg": m / eta, "mu_m_kg": mu * m,
            "P_aux_w": paux}


def default_area(log: DriveLog, area_m2: float | None) -> float:
    if area_m2 is not None:
        if not 0.5 < area_m2 < 10:
            raise ValueError(f"frontal area {area_m2} m^2 is implausible (expected 1.5-4 m^2)")
        return float(area_m2)
    if log.source in SOURCE_DEFAULTS:
        return SOURCE_DEFAULTS[log.source]["A_m2"]
    raise ValueError(f"no default frontal area for a {log.source!r} log; pass area_m2 (m^2)")


def operator_estimate(model: ParamOperator, log: DriveLog, area_m2: float) -> np.ndarray:
    """Raw operator z (unit coordinates), shape (6,). Inputs longer than :data:`OPERATOR_MAX_LEN` (after
    decimation) go through in pieces; their z are averaged, weighted by valid samples."""
    d = log.decimate(OPERATOR_DECIM) if log.rate_hz > 1.5 else log
    f = torch.float32

    def t(x):
        return torch.as_tensor(np.asarray(x)[None], dtype=f)

    n = len(d)
    acc = operator_accel(d.a_ms2, d.grade)
    if n <= OPERATOR_MAX_LEN:
        with torch.no_grad():
            z = model(t(d.v_ms), t(acc), t(d.p_bat_w), torch.tensor([area_m2], dtype=f), t(d.valid))
        return z[0].double().numpy()
    k = -(-n // OPERATOR_MAX_LEN)
    edges = np.linspace(0, n, k + 1).astype(int)
    zs, ws = [], []
    for i0, i1 in zip(edges[:-1], edges[1:], strict=True):
        w = float(d.valid[i0:i1].sum())
        if w == 0:
            continue
        with torch.no_grad():
            z = model(t(d.v_ms[i0:i1]), t(acc[i0:i1]), t(d.p_bat_w[i0:i1]),
                      torch.tensor([area_m2], dtype=f), t(d.valid[i0:i1]))
        zs.append(z[0].double().numpy())
        ws.append(w)
    return np.average(np.array(zs), axis=0, weights=ws)


def log_fit(theta: np.ndarray, log: DriveLog, area_m2: float) -> dict:
    """:func:`~vega_core.pino.baseline.fit_metrics` of ``theta`` on ``log``; logs longer than
    :data:`FIT_CHUNK` samples are evaluated in pieces (same numbers up to float rounding, bounded memory)."""
    n = len(log)
    if n <= FIT_CHUNK:
        return fit_metrics(log_power(theta, log, area_m2), log.p_bat_w, log.valid)
    pieces = [log._take(slice(i, min(i + FIT_CHUNK, n))) for i in range(0, n, FIT_CHUNK)]
    cnt = sum(int(pc.valid.sum()) for pc in pieces)
    if cnt == 0:
        raise ValueError("fit_metrics: no valid samples")
    mean_y = sum(float(pc.p_bat_w[pc.valid].sum()) for pc in pieces) / cnt
    sae = sse = sst = 0.0
    for pc in pieces:
        e = (log_power(theta, pc, area_m2) - pc.p_bat_w)[pc.valid]
        y = pc.p_bat_w[pc.valid]
        sae += float(np.sum(np.abs(e)))
        sse += float(np.sum(e**2))
        sst += float(np.sum((y - mean_y) ** 2))
    return {"mae_w": sae / cnt, "rmse_w": math.sqrt(sse / cnt), "r2": 1.0 - sse / sst if sst > 0 else float("nan"),
            "n": cnt}


def refine_subset(log: DriveLog, max_samples: int | None = None) -> DriveLog:
    """``log`` itself, or (when longer than ``max_samples``, default :data:`MAX_REFINE_SAMPLES`) every k-th
    sample of it, at most ``max_samples`` samples (views, no copies)."""
    max_samples = MAX_REFINE_SAMPLES if max_samples is None else max_samples
    if len(log) <= max_samples:
        return log
    step = -(-len(log) // max_samples)
    sub = log._take(slice(None, None, step))
    sub.meta["refine_stride"] = step
    return sub


def refine(log: DriveLog, area_m2: float, z_ref: np.ndarray, cfg: RefineConfig | None = None,
           mass_kg: float | None = None, z0: np.ndarray | None = None) -> np.ndarray:
    """Minimise the hybrid loss on ``log`` (full rate) from ``z0`` (default ``z_ref``); returns theta (6,)."""
    cfg = cfg or RefineConfig()
    if cfg.w_prior is None:  # adaptive: first pass, then the posterior weight from its residuals
        first = replace(cfg, w_prior=W_PRIOR_FIRST_PASS)
        th1 = refine(log, area_m2, z_ref, first, mass_kg=mass_kg, z0=z0)
        r = (log_power(th1, log, area_m2) - log.p_bat_w)[log.valid]
        tau = min(autocorr_time(r), cfg.tau_max_s * log.rate_hz)
        n_eff = r.size / tau
        w = float(np.mean(r**2) / P_SCALE_W**2 / max(n_eff, 1.0))
        return refine(log, area_m2, z_ref, replace(cfg, w_prior=w), mass_kg=mass_kg, z0=to_unit(th1))
    loss = HybridLoss(w_phys=cfg.w_phys, w_prior=cfg.w_prior, w_sup=0.0)
    loss.prior.sigma = cfg.sigma
    d64 = torch.float64
    v = torch.as_tensor(log.v_ms[None], dtype=d64)
    a = torch.as_tensor(log.a_ms2[None], dtype=d64)
    p = torch.as_tensor(log.p_bat_w[None], dtype=d64)
    mask = torch.as_tensor(log.valid[None], dtype=d64)
    sin_alpha = torch.as_tensor(log.grade[None], dtype=d64) if log.has_grade else None
    area = torch.tensor([area_m2], dtype=d64)
    zr = np.clip(np.asarray(z_ref, dtype=np.float64), 0.03, 0.97)
    zs = np.clip(np.asarray(z0 if z0 is not None else zr, dtype=np.float64), 0.03, 0.97)
    if mass_kg is not None:
        rng = PARAM_RANGES["m_kg"]
        if not rng.lo <= mass_kg <= rng.hi:
            raise ValueError(f"mass anchor {mass_kg} kg outside [{rng.lo}, {rng.hi}] kg")
        zm = (mass_kg - rng.lo) / (rng.hi - rng.lo)
        zr[2] = zs[2] = zm
    u = torch.tensor(np.log(zs / (1 - zs)), dtype=d64, requires_grad=True)
    free = torch.ones(6, dtype=d64)
    if mass_kg is not None:
        free[2] = 0.0
    u_fixed = u.detach().clone()
    z_ref_t = torch.as_tensor(zr[None], dtype=d64)
    opt = torch.optim.LBFGS([u], max_iter=cfg.max_iter, line_search_fn="strong_wolfe", tolerance_grad=1e-10,
                            tolerance_change=1e-14, history_size=20)

    def z_of(uu):
        uu = free * uu + (1 - free) * u_fixed
        return torch.sigmoid(uu)[None]

    def closure():
        opt.zero_grad()
        z = z_of(u)
        total, _ = loss(z, from_unit(z), v, a, p, mask, area, z_ref=z_ref_t, sin_alpha=sin_alpha)
        total.backward()
        return total

    opt.step(closure)
    with torch.no_grad():
        z = z_of(u)[0].numpy()
    if not np.all(np.isfinite(z)):
        raise RuntimeError("refinement diverged (non-finite parameters)")
    return from_unit(z)


def estimate_params(log: DriveLog, model: ParamOperator | None = None, area_m2: float | None = None,
                    mass_kg: float | None = None, refine_cfg: RefineConfig | None = None,
                    z_ref: np.ndarray | None = None, do_refine: bool = True,
                    min_duration_s: float = 120.0, z_start: np.ndarray | None = None) -> Estimate:
    """Operator + refinement on one window (see the module docstring).

    Parameters
    ----------
    log : the window (validated by :func:`~vega_core.pino.logs.check_window`)
    model : trained operator (default: the shipped checkpoint)
    area_m2 : frontal area, m^2 (default per log format)
    mass_kg : optional known mass anchor, kg
    z_ref : reference for the prior (default: the operator's estimate)
    z_start : starting point of the refinement (default: the operator's estimate), e.g. the previous
        window's estimate in a convergence run (warm start)
    """
    from vega_core.pino.train import load_operator

    check_window(log, min_duration_s)
    area = default_area(log, area_m2)
    model = model or load_operator()
    threads = torch.get_num_threads()
    if threads > ESTIMATE_THREADS:
        torch.set_num_threads(ESTIMATE_THREADS)
    try:
        return _estimate(log, model, area, mass_kg, refine_cfg, z_ref, do_refine, z_start)
    finally:
        if threads > ESTIMATE_THREADS:
            torch.set_num_threads(threads)


def _estimate(log: DriveLog, model: ParamOperator, area: float, mass_kg: float | None,
              refine_cfg: RefineConfig | None, z_ref: np.ndarray | None, do_refine: bool,
              z_start: np.ndarray | None) -> Estimate:
    z_raw = operator_estimate(model, log, area)
    theta_raw = from_unit(z_raw)
    if mass_kg is not None:
        theta_raw = theta_raw.copy()
        theta_raw[2] = mass_kg
    fit_raw = log_fit(theta_raw, log, area)
    extra: dict = {}
    if do_refine:
        sub = refine_subset(log)
        if sub is not log:
            extra = {"refine_samples": len(sub), "refine_stride": sub.meta["refine_stride"]}
        theta = refine(sub, area, z_raw if z_ref is None else z_ref, refine_cfg, mass_kg=mass_kg,
                       z0=z_raw if z_start is None else z_start)
        del sub
    else:
        theta = theta_raw
    fit = log_fit(theta, log, area)
    if fit["r2"] < MIN_FIT_R2 or math.isnan(fit["r2"]):
        import warnings

        warnings.warn(f"{log.name}: {poor_fit_message(log, fit)}", stacklevel=3)
    return Estimate(theta=theta, theta_raw=theta_raw, area_m2=area, fit=fit, fit_raw=fit_raw,
                    mass_anchor_kg=mass_kg, extra=extra, grade=log.has_grade)


def poor_fit_message(log: DriveLog, fit: dict) -> str:
    """What a battery-power fit below :data:`MIN_FIT_R2` most likely means, in one line."""
    msg = f"poor battery-power fit (R^2 {fit['r2']:.2f})"
    p = log.p_bat_w[log.valid]
    if p.size and float(np.mean(p)) < 0:
        return (msg + f": the mean battery power is negative ({np.mean(p) / 1000:.2f} kW), so the power sign "
                "looks flipped; VEGA expects P > 0 = discharge (negate the BatteryPower column)")
    return msg + "; check units, sign convention (P > 0 = discharge) and that the log is a real drive"


def vehicle_json(est: Estimate, battery_kwh: float, name: str, extra: dict | None = None) -> dict:
    """A vehicle file ``vega plan --vehicle FILE`` accepts: ``{"params": {...}, "fit": {...}, ...}``;
    ``fit.grade`` says whether the estimate used the road grade (the log's elevation)."""
    params = {**est.params, "A_m2": est.area_m2, "battery_kwh": float(battery_kwh), "name": name}
    out = {"params": params, "fit": {**{k: est.fit[k] for k in ("mae_w", "rmse_w", "r2")}, "grade": est.grade},
           "raw_operator": {"params": as_dict(est.theta_raw),
                            "fit": {k: est.fit_raw[k] for k in ("mae_w", "rmse_w", "r2")}},
           "identifiable": est.identifiable(), "mass_anchor_kg": est.mass_anchor_kg,
           "notes": "VEGA PINO estimate (operator + physics refinement); m, eta, mu and Cd share an exact "
                    "scaling degeneracy in power data - see vega_core.pino docs"}
    if extra:
        out.update(extra)
    return out


__all__ = ["MIN_FIT_R2", "PARAM_NAMES", "Estimate", "RefineConfig", "estimate_params", "identifiable", "log_fit",
           "operator_estimate", "poor_fit_message", "refine", "refine_subset", "vehicle_json", "to_unit"]
