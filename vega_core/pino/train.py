"""Train the PINO parameter operator (CleanRL style: one config dataclass, one readable loop).

Data
----
* synthetic windows (known parameters, :mod:`vega_core.pino.synthetic`): hybrid loss + supervised term
* real windows, split by time / by trip (never by overlapping random windows):
  Tesla Model 3: only the authors' train part (first 757 s); BMW i3: the training trips of :func:`bmw_split`.
  Real windows carry no parameter labels: only the data + physics terms of the hybrid loss. BMW windows carry
  the road grade from elevation (``Windows.s``, sin(alpha)): the loss uses the grade term and the operator sees
  ``a + g sin(alpha)`` (:func:`~vega_core.pino.operator.operator_accel`); synthetic and Tesla windows are flat.

All windows are ``window_s`` long, block-averaged from 10 Hz to ``10 / decim`` Hz.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from vega_core.paths import asset
from vega_core.pino.logs import DriveLog, load_log
from vega_core.pino.losses import HybridLoss
from vega_core.pino.operator import OperatorConfig, ParamOperator, operator_accel
from vega_core.pino.space import from_unit, to_unit
from vega_core.pino.synthetic import DriveConfig, sample_car, synthetic_drive

CHECKPOINT_DIR = asset("pino")
CHECKPOINT = CHECKPOINT_DIR / "pino_operator.pt"

TESLA_AREA_M2 = 2.22  #: Tesla Model 3 frontal area (NREL FASTSim), m^2
BMW_I3_AREA_M2 = 2.38  #: BMW i3 frontal area, m^2
TESLA_SPLIT_S = 757.0  #: authors' split: train = first 757 s, test = the rest


@dataclass
class TrainConfig:
    """Operator training settings (defaults: ~5 min on a 2-core CPU).

    Attributes
    ----------
    seed : int               seed for numpy and torch
    steps : int              optimiser steps
    batch_size : int         windows per step
    lr : float               Adam learning rate (cosine-annealed to 5 %)
    window_s : float         window length, s
    decim : int              block-average factor from 10 Hz (10 -> 1 Hz)
    n_synthetic : int        synthetic training drives (one window each)
    n_val : int              held-out synthetic drives for validation
    real_fraction : float    share of real windows in each batch (0 disables real data)
    real_stride_s : float    stride between real windows inside the training part, s
    bmw_max_trips : int      at most this many BMW training trips (0: none)
    threads : int            torch CPU threads
    operator : OperatorConfig  architecture
    loss : HybridLoss        loss weights
    out : str                checkpoint path ("" = do not save)
    """

    seed: int = 0
    steps: int = 2500
    batch_size: int = 32
    lr: float = 2e-3
    window_s: float = 600.0
    decim: int = 10
    n_synthetic: int = 1500
    n_val: int = 100
    real_fraction: float = 0.25
    real_stride_s: float = 30.0
    bmw_max_trips: int = 36
    threads: int = 1
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    loss: HybridLoss = field(default_factory=HybridLoss)
    out: str = str(CHECKPOINT)

    @classmethod
    def tiny(cls, **kw) -> TrainConfig:
        """A configuration that trains in seconds (tests)."""
        base = dict(steps=40, batch_size=8, n_synthetic=24, n_val=8, bmw_max_trips=2, window_s=300.0,
                    operator=OperatorConfig(width=8, modes=8, n_layers=2, hidden=16), out="")
        base.update(kw)
        return cls(**base)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["loss"] = {k: v for k, v in vars(self.loss).items() if k.startswith("w_")}
        return d


def bmw_split(files: list[Path]) -> tuple[list[Path], list[Path]]:
    """Split BMW trips by trip: every 4th trip (sorted by name, index % 4 == 2) is a test trip."""
    files = sorted(files)
    return [f for i, f in enumerate(files) if i % 4 != 2], [f for i, f in enumerate(files) if i % 4 == 2]


def data_root() -> Path:
    """The real-data mirror (``VEGA_MIRROR``); FileNotFoundError when unset. (The drive logs themselves come
    through :func:`tesla_log` / :func:`bmw_files`, which also download them without a mirror.)"""
    from vega_core.paths import mirror_dir

    m = mirror_dir()
    if m is None:
        raise FileNotFoundError("set VEGA_MIRROR to the data folder (shared/data) to use the real drive logs")
    return m


def tesla_log() -> DriveLog:
    """The Tesla Model 3 drive (source ``drive-tesla-model3``: from the mirror, or downloaded once)."""
    from vega_core.data.sources import fetch_file

    return load_log(fetch_file("drive-tesla-model3", "Tesla3_full.csv"))


def bmw_files() -> list[Path]:
    """The BMW i3 trips (source ``drive-bmw-i3``: from the mirror, or downloaded once), sorted."""
    from vega_core.data.sources import bmw_trips

    return bmw_trips()


@dataclass
class Windows:
    """A stack of equal-length windows (numpy), shapes (N, T) and (N,) / (N, 6).

    ``v`` m/s, ``a`` kinematic acceleration m/s^2, ``p`` battery power W, ``mask`` {0, 1}, ``area`` m^2,
    ``z_true`` / ``known`` the parameter labels of synthetic windows, ``s`` sin(alpha) (N, T) of the road (zeros
    on flat windows)."""

    v: np.ndarray
    a: np.ndarray
    p: np.ndarray
    mask: np.ndarray
    area: np.ndarray
    z_true: np.ndarray
    known: np.ndarray
    s: np.ndarray

    def __len__(self) -> int:
        return int(self.v.shape[0])

    def batch(self, idx: np.ndarray) -> dict[str, torch.Tensor]:
        f = torch.float32
        return {"v": torch.as_tensor(self.v[idx], dtype=f), "a": torch.as_tensor(self.a[idx], dtype=f),
                "p": torch.as_tensor(self.p[idx], dtype=f), "mask": torch.as_tensor(self.mask[idx], dtype=f),
                "area": torch.as_tensor(self.area[idx], dtype=f),
                "z_true": torch.as_tensor(self.z_true[idx], dtype=f),
                "known": torch.as_tensor(self.known[idx], dtype=f), "s": torch.as_tensor(self.s[idx], dtype=f)}


def cut_windows(log: DriveLog, area_m2: float, window_s: float, stride_s: float, decim: int) -> Windows | None:
    """Windows of ``window_s`` every ``stride_s`` inside one log, block-averaged by ``decim``."""
    d = log.decimate(decim)
    n = int(round(window_s * d.rate_hz))
    step = max(1, int(round(stride_s * d.rate_hz)))
    starts = list(range(0, len(d) - n + 1, step))
    starts = [s for s in starts if d.valid[s : s + n].mean() > 0.8]
    if not starts:
        return None
    theta = log.meta.get("theta")
    z = to_unit(theta) if theta is not None else np.full(6, 0.5)
    k = len(starts)
    sin = d.grade if d.has_grade else np.zeros(len(d))
    return Windows(v=np.stack([d.v_ms[s : s + n] for s in starts]), a=np.stack([d.a_ms2[s : s + n] for s in starts]),
                   p=np.stack([d.p_bat_w[s : s + n] for s in starts]),
                   mask=np.stack([d.valid[s : s + n] for s in starts]).astype(np.float64),
                   area=np.full(k, area_m2), z_true=np.tile(z, (k, 1)), known=np.full(k, float(theta is not None)),
                   s=np.stack([sin[s : s + n] for s in starts]))


def stack(ws: list[Windows | None]) -> Windows:
    ws = [w for w in ws if w is not None]
    if not ws:
        raise ValueError("no training windows: logs shorter than the window")
    return Windows(*(np.concatenate([getattr(w, f) for w in ws]) for f in Windows.__dataclass_fields__))


def synthetic_windows(n: int, seed: int, window_s: float, decim: int) -> Windows:
    """``n`` synthetic drives with random cars, one window each."""
    rng = np.random.default_rng(seed)
    cfg = DriveConfig(duration_s=window_s)
    out = []
    for i in range(n):
        car = sample_car(rng)
        cfg_i = DriveConfig(duration_s=window_s, p_urban=float(rng.uniform(0.2, 0.9)))
        log = synthetic_drive(car, seed=seed * 100_003 + i, cfg=cfg_i)
        out.append(cut_windows(log, car["A_m2"], cfg.duration_s, cfg.duration_s, decim))
    return stack(out)


def real_windows(cfg: TrainConfig) -> Windows | None:
    """Tesla train part + BMW training trips (None when the logs are neither in the mirror nor downloadable)."""
    from vega_core.data.files import SourceError

    try:
        tesla = tesla_log().slice_time(0.0, TESLA_SPLIT_S)
        files = bmw_split(bmw_files())[0][: cfg.bmw_max_trips]
    except (FileNotFoundError, SourceError):
        return None
    ws = [cut_windows(tesla, TESLA_AREA_M2, min(cfg.window_s, tesla.duration_s - 1), cfg.real_stride_s, cfg.decim)]
    ws += [cut_windows(load_log(f), BMW_I3_AREA_M2, cfg.window_s, cfg.real_stride_s, cfg.decim) for f in files]
    ws = [w for w in ws if w is not None]
    if not ws:
        return None
    n = min(w.v.shape[1] for w in ws)  # the Tesla part may be shorter than window_s
    ws = [Windows(w.v[:, :n], w.a[:, :n], w.p[:, :n], w.mask[:, :n], w.area, w.z_true, w.known, w.s[:, :n])
          for w in ws]
    return stack(ws)


def train(cfg: TrainConfig, progress: bool = True) -> tuple[ParamOperator, dict]:
    """Train; returns the operator and a metrics dict (also saved next to the checkpoint when ``cfg.out``)."""
    from rich.console import Console
    from rich.progress import Progress

    t0 = time.time()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)

    # ---- data
    syn = synthetic_windows(cfg.n_synthetic, cfg.seed + 1, cfg.window_s, cfg.decim)
    val = synthetic_windows(cfg.n_val, cfg.seed + 7919, cfg.window_s, cfg.decim)
    real = real_windows(cfg) if cfg.real_fraction > 0 else None
    if real is None and cfg.real_fraction > 0:
        import warnings

        warnings.warn("PINO training on SYNTHETIC drives only: the real drive logs are unavailable (set VEGA_MIRROR; "
                      "or set real_fraction=0 to ask for this)", stacklevel=2)
    n_real_b = int(round(cfg.batch_size * cfg.real_fraction)) if real is not None else 0
    t_data = time.time() - t0

    # ---- model
    model = ParamOperator(cfg.operator)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.steps, eta_min=0.05 * cfg.lr)
    loss_fn = cfg.loss
    history = []

    def step_on(b):
        z = model(b["v"], operator_accel(b["a"], b["s"]), b["p"], b["area"], b["mask"])
        theta = from_unit(z)
        return loss_fn(z, theta, b["v"], b["a"], b["p"], b["mask"], b["area"], z_true=b["z_true"], known=b["known"],
                       sin_alpha=b["s"])

    with Progress(console=Console(stderr=True), disable=not progress) as bar:
        task = bar.add_task("training PINO operator", total=cfg.steps)
        for it in range(cfg.steps):
            bs = syn.batch(rng.integers(0, len(syn), cfg.batch_size - n_real_b))
            total, parts = step_on(bs)
            if n_real_b:
                br = real.batch(rng.integers(0, len(real), n_real_b))
                t_r, p_r = step_on(br)
                total = total + cfg.real_fraction * t_r
                parts.update({f"real_{k}": x for k, x in p_r.items()})
            opt.zero_grad()
            total.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            sched.step()
            if it % 50 == 0 or it == cfg.steps - 1:
                history.append({"step": it, "loss": float(total.detach()), **parts})
            bar.advance(task)

    # ---- validation on held-out synthetic drives
    model.eval()
    with torch.no_grad():
        b = val.batch(np.arange(len(val)))
        z = model(b["v"], b["a"], b["p"], b["area"], b["mask"]).numpy()
    th, th_true = from_unit(z), from_unit(val.z_true)
    rel = np.abs(th / th_true - 1.0)
    from vega_core.pino.space import PARAM_NAMES

    metrics = {"train_s": time.time() - t0, "data_s": t_data, "n_synthetic_windows": len(syn),
               "n_real_windows": 0 if real is None else len(real), "operator_params": model.n_params(),
               "val_median_rel_err": dict(zip(PARAM_NAMES, np.median(rel, 0).round(4).tolist(), strict=True)),
               "val_median_rel_err_m_over_eta": float(np.median(np.abs(
                   (th[:, 2] / th[:, 4]) / (th_true[:, 2] / th_true[:, 4]) - 1))),
               "final": history[-1], "history": history}
    if cfg.out:
        save_checkpoint(model, cfg, metrics, Path(cfg.out))
    return model, metrics


def save_checkpoint(model: ParamOperator, cfg: TrainConfig, metrics: dict, path: Path) -> None:
    """``path`` (.pt: weights + operator config) and ``path.with_suffix('.json')`` (train config + metrics)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.to(torch.float32) for k, v in model.state_dict().items()}
    torch.save({"operator": cfg.operator.to_dict(), "state_dict": state}, path)
    path.with_suffix(".json").write_text(json.dumps({"config": cfg.to_dict(), "metrics": metrics}, indent=1))


def load_operator(path: str | Path | None = None) -> ParamOperator:
    """The operator saved at ``path`` (default: the shipped ``assets/pino/pino_operator.pt``).

    The ``.pt`` holds plain values only (``{"operator": {int fields}, "state_dict": {name: tensor}}``) and is
    read with ``torch.load(..., weights_only=True)``: a pickle that would import or call Python objects is
    refused before anything runs. Anything that is not such a checkpoint raises ``ValueError``.
    """
    import pickle
    import warnings

    path = Path(path or CHECKPOINT)
    if path.is_dir():
        raise ValueError(f"PINO checkpoint {path} is a directory: give a .pt file written by 'vega pino train'")
    if not path.is_file():
        raise FileNotFoundError(f"no PINO checkpoint at {path}; run 'vega pino train' first")
    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols it then refuses anyway
            warnings.simplefilter("ignore", UserWarning)
            ck = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        from vega_core.rl.policy import weights_only_reason

        raise ValueError(f"refused to load PINO checkpoint {path}: it is not a weights-only checkpoint "
                         f"({weights_only_reason(exc)}); VEGA never runs code from a file - give a .pt written "
                         f"by 'vega pino train'") from None
    except Exception as exc:  # zip reader, EOF, unknown format
        msg = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"PINO checkpoint {path} is not a checkpoint file ({msg}); give a .pt written by "
                         f"'vega pino train'") from None
    try:
        if not isinstance(ck, dict) or not isinstance(ck.get("operator"), dict):
            raise TypeError("no 'operator' config")
        model = ParamOperator(OperatorConfig(**ck["operator"]))
        model.load_state_dict(ck["state_dict"])
    except (TypeError, KeyError, RuntimeError, ValueError) as exc:
        raise ValueError(f"PINO checkpoint {path} is not a PINO operator ({str(exc).splitlines()[0][:200]}); "
                         f"give a .pt written by 'vega pino train'") from None
    model.eval()
    return model
