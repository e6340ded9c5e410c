"""Masked categorical MLP policy (actor) with a value head (critic), and a fast numpy forward for planning.

Input: the normalised 26-value observation (:func:`vega_core.rl.features.normalise`); output: 9 logits,
masked to ``-1e9`` where :meth:`EVRoutingEnv.action_masks` is False.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

from vega_core.rl.features import N_ACTIONS, OBS_DIM

MASK_VALUE = -1e9


def _layer(i: int, o: int, std: float = float(np.sqrt(2))) -> nn.Linear:
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class MaskedPolicy(nn.Module):
    """Separate actor and critic MLPs (tanh), CleanRL initialisation.

    Parameters
    ----------
    hidden : int  width of the two hidden layers of each MLP
    """

    def __init__(self, hidden: int = 128) -> None:
        super().__init__()
        self.hidden = int(hidden)
        self.actor = nn.Sequential(_layer(OBS_DIM, hidden), nn.Tanh(), _layer(hidden, hidden), nn.Tanh(),
                                   _layer(hidden, N_ACTIONS, 0.01))
        self.critic = nn.Sequential(_layer(OBS_DIM, hidden), nn.Tanh(), _layer(hidden, hidden), nn.Tanh(),
                                    _layer(hidden, 1, 1.0))

    def masked_logits(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """(B, 9) logits with masked actions at ``MASK_VALUE``."""
        return torch.where(mask, self.actor(x), torch.full((), MASK_VALUE, dtype=x.dtype))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def get_action_and_value(self, x: torch.Tensor, mask: torch.Tensor, action: torch.Tensor | None = None):
        """CleanRL-style: (action, log_prob, entropy, value) for a batch ``x`` (B, 26) and ``mask`` (B, 9)."""
        dist = Categorical(logits=self.masked_logits(x, mask))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.get_value(x)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path, meta: dict | None = None) -> Path:
        """Write ``{"state_dict", "hidden", "meta"}`` atomically (tmp file + rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        torch.save({"state_dict": self.state_dict(), "hidden": self.hidden, "meta": meta or {}}, tmp)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> tuple[MaskedPolicy, dict]:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no policy checkpoint at {path}: train one with 'vega train'")
        ck = torch.load(path, map_location="cpu", weights_only=False)
        if "state_dict" not in ck:
            ck = ck.get("policy", ck)
        pol = cls(hidden=int(ck["hidden"]))
        pol.load_state_dict(ck["state_dict"])
        return pol, dict(ck.get("meta", {}))


class NumpyActor:
    """Greedy numpy forward of the actor (no torch overhead per step); argmax over masked logits."""

    def __init__(self, policy: MaskedPolicy) -> None:
        lins = [m for m in policy.actor if isinstance(m, nn.Linear)]
        self.w = [m.weight.detach().double().numpy().T.copy() for m in lins]
        self.b = [m.bias.detach().double().numpy().copy() for m in lins]

    def logits(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float64)
        for i, (w, b) in enumerate(zip(self.w, self.b, strict=True)):
            h = h @ w + b
            if i < len(self.w) - 1:
                h = np.tanh(h)
        return h

    def act(self, x: np.ndarray, mask: np.ndarray) -> int:
        lg = np.where(mask, self.logits(x), MASK_VALUE)
        return int(np.argmax(lg))


def policy_summary(meta: dict) -> str:
    return json.dumps({k: meta[k] for k in sorted(meta) if k not in ("args",)}, default=str)[:400]
