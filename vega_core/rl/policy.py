"""Masked categorical MLP policy (actor) with a value head (critic), and a fast numpy forward for planning.

Input: the normalised observation, 26 values (Table II) or 32 (the "vehicle" set; :func:`vega_core.rl.features.normalise`); output: 9 logits,
masked to ``-1e9`` where :meth:`EVRoutingEnv.action_masks` is False.

Checkpoint format (weights only; nothing in a policy file can run code)
-----------------------------------------------------------------------
A policy is two files side by side:

- ``X.pt``: the ``state_dict`` only (a flat ``{name: tensor}``), written with ``torch.save`` and read with
  ``torch.load(..., weights_only=True)``;
- ``X.json``: everything else, as JSON: ``{"format": "vega-policy", "version": 2, "hidden", "obs_dim",
  "n_actions", "weights": "X.pt", "weights_sha256", "meta"}`` (``meta``: training args, action set, teacher
  statistics, final PPO row, ...). ``weights_sha256`` ties the pair together: a ``.pt`` that does not match
  its ``.json`` (another file, a half-finished save) is refused.

:meth:`MaskedPolicy.load` raises ``ValueError`` for anything else: a pickle that would import or call Python
objects (refused by the weights-only unpickler before anything runs), random bytes, a JSON file, a
directory, a missing or mismatching ``.json``, wrong tensor shapes. The single-file layout of earlier VEGA
versions (``{"state_dict", "hidden", "meta"}`` of plain values) is still read, weights-only as well.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

from vega_core.rl.features import N_ACTIONS, OBS_DIM, OBS_SETS

MASK_VALUE = -1e9
OBS_WIDTHS = frozenset(len(v) for v in OBS_SETS.values())  #: input widths a policy may have (26, 32)


def _layer(i: int, o: int, std: float = float(np.sqrt(2))) -> nn.Linear:
    lin = nn.Linear(i, o)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class MaskedPolicy(nn.Module):
    """Separate actor and critic MLPs (tanh), CleanRL initialisation.

    Parameters
    ----------
    hidden : int   width of the two hidden layers of each MLP
    obs_dim : int  input width: 26 (Table II) or 32 (the ``"vehicle"`` observation set,
                   :data:`vega_core.rl.features.OBS_SETS`)
    """

    def __init__(self, hidden: int = 128, obs_dim: int = OBS_DIM) -> None:
        super().__init__()
        if obs_dim not in OBS_WIDTHS:
            raise ValueError(f"policy input width {obs_dim} is none of the observation sets' {sorted(OBS_WIDTHS)}")
        self.hidden = int(hidden)
        self.obs_dim = int(obs_dim)
        self.actor = nn.Sequential(_layer(obs_dim, hidden), nn.Tanh(), _layer(hidden, hidden), nn.Tanh(),
                                   _layer(hidden, N_ACTIONS, 0.01))
        self.critic = nn.Sequential(_layer(obs_dim, hidden), nn.Tanh(), _layer(hidden, hidden), nn.Tanh(),
                                    _layer(hidden, 1, 1.0))

    @classmethod
    def widened_from(cls, other: MaskedPolicy, obs_dim: int) -> MaskedPolicy:
        """A copy of ``other`` taking ``obs_dim >= other.obs_dim`` inputs: the extra input columns of both first
        layers are zero, so the copy acts exactly as ``other`` until training gives them weight (a warm start
        of a ``"vehicle"`` policy from a Table II one)."""
        if obs_dim < other.obs_dim:
            raise ValueError(f"cannot narrow a policy from {other.obs_dim} to {obs_dim} inputs")
        new = cls(other.hidden, obs_dim)
        state = {k: v.clone() for k, v in other.state_dict().items()}
        for k in ("actor.0.weight", "critic.0.weight"):
            w = torch.zeros(other.hidden, obs_dim, dtype=state[k].dtype)
            w[:, :other.obs_dim] = state[k]
            state[k] = w
        new.load_state_dict(state)
        return new

    def masked_logits(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """(B, 9) logits with masked actions at ``MASK_VALUE``."""
        return torch.where(mask, self.actor(x), torch.full((), MASK_VALUE, dtype=x.dtype))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def get_action_and_value(self, x: torch.Tensor, mask: torch.Tensor, action: torch.Tensor | None = None):
        """CleanRL-style: (action, log_prob, entropy, value) for a batch ``x`` (B, obs_dim) and ``mask`` (B, 9)."""
        dist = Categorical(logits=self.masked_logits(x, mask))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.get_value(x)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path, meta: dict | None = None) -> Path:
        """Write ``path`` (weights) and :func:`meta_path` ``(path)`` (JSON metadata), each atomically."""
        path = Path(path)
        if path.suffix == ".json":
            raise ValueError(f"policy path {path} ends in .json: give the weights file (e.g. {path.stem}.pt); "
                             f"the metadata goes beside it as .json")
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        torch.save({k: v.detach().cpu() for k, v in self.state_dict().items()}, tmp)
        doc = {"format": POLICY_FORMAT, "version": POLICY_VERSION, "hidden": self.hidden, "obs_dim": self.obs_dim,
               "n_actions": N_ACTIONS, "weights": path.name, "weights_sha256": _sha256(tmp), "meta": meta or {}}
        write_json_atomic(meta_path(path), doc)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> tuple[MaskedPolicy, dict]:
        """``(policy, meta)`` of a checkpoint written by :meth:`save` (weights-only; see the module docstring).

        Raises
        ------
        FileNotFoundError
            when nothing exists at ``path``.
        ValueError
            when ``path`` is not a VEGA policy (a pickle with Python objects, random bytes, JSON, a directory,
            missing/mismatching metadata, wrong shapes).
        """
        path = Path(path)
        if path.is_dir():
            raise ValueError(f"policy {path} is a directory: give a policy file (.pt) written by 'vega train'")
        if not path.is_file():
            raise FileNotFoundError(f"no policy checkpoint at {path}: train one with 'vega train'")
        if path.suffix == ".json":
            raise ValueError(f"policy {path} is the JSON metadata: give the weights file beside it (.pt)")
        ck = load_weights(path, "policy")
        hidden: int | None = None
        if isinstance(ck, dict) and isinstance(ck.get("state_dict"), dict):  # single file of earlier versions
            state, meta = ck["state_dict"], ck.get("meta", {})
            hidden = ck.get("hidden")
        elif isinstance(ck, dict) and isinstance(ck.get("policy"), dict):  # a PPO training checkpoint
            state = ck["policy"]
            if "hidden" in ck:  # single file of earlier versions
                meta, hidden = {}, ck["hidden"]
            else:
                doc = read_json_sidecar(path.with_name(path.name + ".json"), path, "checkpoint")
                if doc.get("format") != CKPT_FORMAT:
                    raise ValueError(f"{path.name}.json is not VEGA training-checkpoint metadata")
                summary = doc.get("summary", {})
                meta = {k: v for k, v in summary.items() if k != "history"} if isinstance(summary, dict) else {}
                hidden = doc.get("hidden")
        else:
            state = ck
            doc = read_json_sidecar(meta_path(path), path, "policy")
            if doc.get("format") != POLICY_FORMAT:
                raise ValueError(f"{meta_path(path)} is not VEGA policy metadata (format {doc.get('format')!r})")
            meta, hidden = doc.get("meta", {}), doc.get("hidden")
        if not isinstance(meta, dict):
            raise ValueError(f"policy {path}: metadata 'meta' must be a JSON object, got {type(meta).__name__}")
        pol = cls(hidden=_hidden_of(state, path, hidden), obs_dim=int(state["actor.0.weight"].shape[1]))
        try:
            pol.load_state_dict(state)
        except (RuntimeError, KeyError, TypeError) as exc:
            raise ValueError(f"policy {path} does not fit the VEGA policy network ({str(exc).splitlines()[0]}); "
                             f"give a file written by 'vega train'") from None
        return pol, dict(meta)


POLICY_FORMAT = "vega-policy"
POLICY_VERSION = 2
#: format tag of the JSON beside a PPO training checkpoint (:mod:`vega_core.rl.ppo`)
CKPT_FORMAT = "vega-ppo-checkpoint"


def meta_path(path: str | Path) -> Path:
    """The JSON metadata file of the policy weights at ``path`` (``X.pt`` -> ``X.json``)."""
    return Path(path).with_suffix(".json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, torch.Tensor):
        return o.tolist()
    return str(o)


def write_json_atomic(path: Path, doc: dict) -> None:
    """Write ``doc`` as JSON to ``path`` via a tmp file + rename (numpy scalars become numbers)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, default=_json_default))
    os.replace(tmp, path)


def load_weights(path: Path, what: str):
    """``torch.load(path, weights_only=True)`` with every failure turned into a clear ``ValueError``.

    The weights-only unpickler refuses any pickle that would import or call a Python object *before* it runs
    anything, so a crafted file cannot execute code here.
    """
    import warnings

    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols it then refuses anyway
            warnings.simplefilter("ignore", UserWarning)
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise ValueError(f"refused to load {what} {path}: it is not a weights-only checkpoint "
                         f"({weights_only_reason(exc)}); VEGA reads tensors and plain values only and never runs "
                         f"code from a file - use a file written by 'vega train'") from None
    except IsADirectoryError:
        raise ValueError(f"{what} {path} is a directory: give a checkpoint file written by 'vega train'") from None
    except PermissionError as exc:
        raise ValueError(f"cannot read {what} {path} ({exc.strerror})") from None
    except Exception as exc:  # zip reader, EOF, unknown format: not a torch checkpoint
        msg = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{what} {path} is not a checkpoint file ({msg}); "
                         f"use a file written by 'vega train'") from None


def weights_only_reason(exc: BaseException) -> str:
    """The short reason in torch's weights-only refusal (e.g. ``GLOBAL posix.system``, ``Unsupported operand``)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    for ln in lines:
        if "GLOBAL" in ln:
            g = ln[ln.index("GLOBAL"):].split()
            return f"it would import the Python object {g[1] if len(g) > 1 else '?'}"
    for i, ln in enumerate(lines):
        if "WeightsUnpickler error:" in ln:
            rest = ln.split("WeightsUnpickler error:", 1)[1].strip() or (lines[i + 1] if i + 1 < len(lines) else "")
            return f"unsupported pickle content: {rest[:120]}"
    return (lines[0][:120] if lines else type(exc).__name__)


def read_json_sidecar(meta: Path, weights: Path, what: str) -> dict:
    """The JSON metadata beside ``weights``, checked against the weights' sha256 (``ValueError`` otherwise)."""
    if not meta.is_file():
        raise ValueError(f"{what} {weights} has no metadata file {meta.name} beside it (VEGA writes both; an "
                         f"older single-file checkpoint must be re-saved, see vega_core.rl.policy)")
    try:
        doc = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"metadata {meta} of {what} {weights} is not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"metadata {meta} of {what} {weights} must be a JSON object")
    want = doc.get("weights_sha256")
    if want is not None and want != _sha256(weights):
        raise ValueError(f"{what} {weights} does not match its metadata {meta.name} (sha256 differs: another file, "
                         f"or an interrupted save); save the {what} again")
    return doc


def _hidden_of(state, path: Path, hidden) -> int:
    """Hidden width from the tensors (checked against the recorded one); ``ValueError`` when not a policy."""
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, torch.Tensor)
                                              for k, v in state.items()):
        raise ValueError(f"policy {path} holds no policy weights (expected a {{name: tensor}} state_dict); "
                         f"give a file written by 'vega train'")
    w = state.get("actor.0.weight")
    if w is None or w.ndim != 2 or w.shape[1] not in OBS_WIDTHS:
        raise ValueError(f"policy {path} has no actor input layer of width {' or '.join(map(str, sorted(OBS_WIDTHS)))}; "
                         f"give a file written by 'vega train'")
    h = int(w.shape[0])
    if hidden is not None and (not isinstance(hidden, int) or isinstance(hidden, bool) or int(hidden) != h):
        raise ValueError(f"policy {path}: metadata says hidden={hidden!r} but the weights have {h}")
    return h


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
