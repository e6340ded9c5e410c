"""Training curves of a ``vega train`` run as a picture (matplotlib, the ``dev`` extra).

Reads the ``<policy>.history.json`` that :func:`vega_core.rl.ppo.train` writes beside a policy (one row per PPO
update: ``global_step``, ``stage``, ``success_rate``, ``depletion_rate``, ``return_mean``, ``episode_length``,
``entropy``, ...; the rates are over the last 200 finished episodes) and plots them against environment steps,
with the curriculum stage shaded. Usage::

    python -m vega_core.rl.curves RUN.history.json --out docs/figures/training_realistic.png [--title TEXT]

It writes only the ``--out`` file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: (history key, axis label) of the four panels
PANELS = (("success_rate", "success rate (last 200 episodes)"), ("depletion_rate", "depletion rate"),
          ("return_mean", "mean episode return"), ("episode_length", "mean episode length (steps)"))


def smooth(y: np.ndarray, k: int = 9) -> np.ndarray:
    """Centred moving average over ``k`` updates (edges: the shorter window), NaNs ignored."""
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(y)
    num = np.convolve(np.where(ok, y, 0.0), np.ones(k), mode="same")
    den = np.convolve(ok.astype(np.float64), np.ones(k), mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


def plot_history(history: list[dict], out: Path, title: str = "") -> Path:
    """Four panels of :data:`PANELS` against environment steps (millions); writes ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not history:
        raise ValueError("the training history is empty: nothing to plot")
    x = np.array([r["global_step"] for r in history], dtype=np.float64) / 1e6
    stage = np.array([r.get("stage", 0) for r in history])
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for ax, (key, label) in zip(axes.ravel(), PANELS, strict=True):
        y = np.array([r.get(key, np.nan) for r in history], dtype=np.float64)
        ax.plot(x, y, color="#9db4d6", lw=0.8)
        ax.plot(x, smooth(y), color="#1f4e9c", lw=1.6)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
        for s in np.unique(stage):  # shade alternate curriculum stages
            if s % 2 == 0:
                sel = x[stage == s]
                ax.axvspan(sel.min(), sel.max(), color="0.92", zorder=0)
    for ax in axes[1]:
        ax.set_xlabel("environment steps (millions)")
    top = axes[0, 0]
    for s in np.unique(stage):
        sel = x[stage == s]
        top.text(sel.mean(), 1.02, str(s), transform=top.get_xaxis_transform(), ha="center", fontsize=7)
    fig.suptitle(title or "PPO training (curriculum stage numbers on top, alternate stages shaded)", fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Plot a vega train history (.history.json) as a PNG")
    ap.add_argument("history", help="the <policy>.history.json written beside a trained policy")
    ap.add_argument("--out", required=True, help="PNG file to write")
    ap.add_argument("--title", default="")
    a = ap.parse_args(argv)
    src = Path(a.history)
    try:
        doc = json.loads(src.read_text())
    except FileNotFoundError:
        ap.exit(2, f"curves: error: {src} does not exist; give the .history.json written beside a trained policy "
                   "(e.g. assets/policy/vega_policy.history.json)\n")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        ap.exit(2, f"curves: error: {src} is not a readable training history ({exc})\n")
    hist = doc.get("history") if isinstance(doc, dict) else doc
    if not isinstance(hist, list) or not hist:
        ap.exit(2, f"curves: error: {src} holds no training history (expected a list of update records under "
                   "'history')\n")
    if Path(a.out).resolve() == src.resolve():
        ap.exit(2, "curves: error: --out is the history file itself; give a .png path\n")
    print(plot_history(hist, Path(a.out), a.title))
    return 0


if __name__ == "__main__":
    sys.exit(main())
