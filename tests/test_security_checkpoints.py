"""Issue 16 section 2: policy / training / PINO checkpoints are loaded weights-only; a crafted pickle runs nothing.

Every crafted file's ``__reduce__`` would run ``touch MARKER`` when unpickled by a full unpickler; the tests
assert it is refused with a clear ``ValueError`` (CLI exit code 2) and that the marker is never created.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle

import numpy as np
import pytest
import torch

from vega_core.rl import DEFAULT_POLICY, EXTENDED_POLICY, PAPER_POLICY, QUICK_POLICY, TABLE2_POLICY
from vega_core.rl.features import N_ACTIONS
from vega_core.rl.policy import MaskedPolicy, NumpyActor, meta_path


class _Evil:
    """Unpickling this calls ``os.system('touch MARKER')``."""

    def __init__(self, marker) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch '{self.marker}'",))


def _crafted(tmp_path, kind: str, marker) -> object:
    """A malicious checkpoint: ``legacy`` raw pickle, ``zip`` torch.save archive, or ``ckpt`` (PPO layout)."""
    path = tmp_path / f"evil-{kind}.pt"
    evil = _Evil(marker)
    if kind == "legacy":
        with open(path, "wb") as f:
            pickle.dump({"state_dict": evil, "hidden": 32, "meta": {}}, f)
    elif kind == "zip":
        torch.save({"state_dict": {"actor.0.weight": evil}, "hidden": 32, "meta": {}}, path)
    else:
        torch.save({"policy": {}, "optimizer": evil, "torch_rng": torch.zeros(3, dtype=torch.uint8)}, path)
        (tmp_path / f"{path.name}.json").write_text("{}")
    return path


def test_crafted_files_really_run_code_with_a_full_unpickler(tmp_path):
    """Control: the crafted files are genuinely malicious (so the refusal tests below mean something)."""
    for kind in ("legacy", "zip"):
        marker = tmp_path / f"control-{kind}"
        try:
            torch.load(_crafted(tmp_path, kind, marker), weights_only=False)
        except RuntimeError:  # a raw pickle runs while torch reads it as the "magic number", then fails
            pass
        assert marker.exists()


@pytest.mark.parametrize("kind", ["legacy", "zip", "ckpt"])
def test_crafted_policy_is_refused_and_runs_nothing(tmp_path, kind):
    from vega_core.pino.train import load_operator
    from vega_core.rl.ppo import load_checkpoint

    marker = tmp_path / "pwned"
    path = _crafted(tmp_path, kind, marker)
    for load in (MaskedPolicy.load, load_checkpoint, load_operator):
        with pytest.raises(ValueError, match="refused to load .*not a weights-only checkpoint"):
            load(path)
    assert not marker.exists()


def test_crafted_vega_policy_env_refused_by_planner_and_cli(tmp_path, monkeypatch, graph_fr, capsys):
    """``VEGA_POLICY=evil.pt vega plan ... --planner vega``: exit code 2, one clear line, nothing executed."""
    from vega_core.cli import main
    from vega_core.planners.registry import get_planner
    from vega_core.planners.trip import PlanOptions
    from vega_core.vehicles.load import load_vehicle

    marker = tmp_path / "pwned"
    for kind in ("legacy", "zip"):
        evil = _crafted(tmp_path, kind, marker)
        monkeypatch.setenv("VEGA_POLICY", str(evil))
        s, _ = graph_fr.nearest_node(48.8566, 2.3522)
        t, _ = graph_fr.nearest_node(48.0, 2.0)
        with pytest.raises(ValueError, match="refused to load policy"):
            get_planner("vega").fn(graph_fr, s, t, load_vehicle("model3-pino"), PlanOptions.paper())
        capsys.readouterr()
        rc = main(["plan", "--region", "fr", "--from", "Paris", "--to", "Toulouse", "--planner", "vega"])
        err = capsys.readouterr().err
        assert rc == 2 and "refused to load policy" in err and "Traceback" not in err
    assert not marker.exists()


def test_crafted_training_checkpoint_refused_on_resume(tmp_path, graph_fr, capsys):
    from vega_core.cli import main
    from vega_core.rl.ppo import make_args, train

    marker = tmp_path / "pwned"
    for kind in ("legacy", "zip", "ckpt"):
        evil = _crafted(tmp_path, kind, marker)
        args = make_args("tiny", out=str(tmp_path / "o.pt"), checkpoint=str(evil), resume=True)
        with pytest.raises(ValueError, match="refused to load checkpoint"):
            train(args, graph=graph_fr)
        capsys.readouterr()
        rc = main(["train", "--config", "tiny", "--resume", "--checkpoint", str(evil), "--out",
                   str(tmp_path / "o.pt")])
        err = capsys.readouterr().err
        assert rc == 2 and "refused to load checkpoint" in err and "Traceback" not in err
    assert not marker.exists()
    assert not (tmp_path / "o.pt").exists()


def _junk(tmp_path) -> dict:
    rnd = tmp_path / "random.pt"
    rnd.write_bytes(np.random.default_rng(0).bytes(4096))
    js = tmp_path / "policy.pt"
    js.write_text(json.dumps({"state_dict": {}, "hidden": 128}))
    jsn = tmp_path / "meta.json"
    jsn.write_text("{}")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    d = tmp_path / "adir.pt"
    d.mkdir()
    arr = tmp_path / "array.pt"  # a weights-only-valid file that is not a policy
    torch.save({"x": torch.zeros(3)}, arr)
    return {"random bytes": rnd, "JSON": js, "a .json": jsn, "empty": empty, "directory": d, "tensors": arr}


def test_non_checkpoint_files_give_clear_value_errors(tmp_path, capsys):
    from vega_core.cli import main
    from vega_core.pino.train import load_operator
    from vega_core.rl.ppo import load_checkpoint

    for what, path in _junk(tmp_path).items():
        for load in (MaskedPolicy.load, load_checkpoint, load_operator):
            with pytest.raises(ValueError, match=r"refused to load|not a|directory|JSON|metadata|no policy weights") as ei:
                load(path)
            assert str(path) in str(ei.value) or path.name in str(ei.value), (what, load)
        capsys.readouterr()
        rc = main(["train", "--config", "tiny", "--resume", "--checkpoint", str(path), "--out",
                   str(tmp_path / "o.pt")])
        err = capsys.readouterr().err
        assert rc == 2 and "Traceback" not in err, (what, err)
    with pytest.raises(FileNotFoundError, match="vega train"):
        MaskedPolicy.load(tmp_path / "missing.pt")


def test_policy_pair_must_match(tmp_path):
    """The .pt and its .json are tied by sha256: a swapped, missing or broken .json is refused."""
    torch.manual_seed(0)
    a = MaskedPolicy(16).save(tmp_path / "a.pt", meta={"who": "a"})
    b = MaskedPolicy(16).save(tmp_path / "b.pt", meta={"who": "b"})
    assert torch.load(a, weights_only=True).keys() == MaskedPolicy(16).state_dict().keys()  # tensors only
    doc = json.loads(meta_path(a).read_text())
    assert doc["format"] == "vega-policy" and doc["hidden"] == 16 and doc["meta"] == {"who": "a"}
    meta_path(b).write_text(meta_path(a).read_text())
    with pytest.raises(ValueError, match="does not match its metadata"):
        MaskedPolicy.load(b)
    meta_path(b).unlink()
    with pytest.raises(ValueError, match="no metadata file"):
        MaskedPolicy.load(b)
    meta_path(b).write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        MaskedPolicy.load(b)
    doc["hidden"] = 32
    meta_path(a).write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="hidden=32"):
        MaskedPolicy.load(a)
    with pytest.raises(ValueError, match=r"\.json"):
        MaskedPolicy(16).save(tmp_path / "c.json")


def test_legacy_single_file_policy_still_loads_weights_only(tmp_path):
    torch.manual_seed(1)
    pol = MaskedPolicy(16)
    p = tmp_path / "old.pt"
    torch.save({"state_dict": pol.state_dict(), "hidden": 16, "meta": {"args": {"action_set": "paper"}}}, p)
    pol2, meta = MaskedPolicy.load(p)
    assert meta == {"args": {"action_set": "paper"}}
    for (k, v), w in zip(pol.state_dict().items(), pol2.state_dict().values(), strict=True):
        assert torch.equal(v, w), k


#: sha256 over (name, dtype, shape, bytes) of every tensor of the shipped policies, taken from the files as
#: they were before the weights-only migration: the migration changed no weight (the Table II policy was the
#: shipped ``vega_policy.pt`` until issue 15, whose policy replaced it).
SHIPPED_WEIGHTS_SHA256 = {
    DEFAULT_POLICY: "2ce7f881762a118ca4cce032b98750e35e47980f1da3dc3bca838ef84e784336",
    TABLE2_POLICY: "32e780eea93cfefe5b58a6a2ba9ec06965164807257052408efd5223c91e10e6",
    EXTENDED_POLICY: "8b2a1e5c5821552d0e34bd9ed55675d5a9fe022ce8e54d59802c74b1e49bd559",
    PAPER_POLICY: "81b064b9636d2345f0c3f066737345f9c68574e0443f5c7f6eff17a70de954fe",
    QUICK_POLICY: "bb3785603bf1849afc17828942a2367036ec494e93fe844dd528790fb629c1bd",
}


@pytest.mark.parametrize("path", list(SHIPPED_WEIGHTS_SHA256), ids=lambda p: p.stem)
def test_shipped_policies_are_weights_only_and_unchanged(path):
    sd = torch.load(path, map_location="cpu", weights_only=True)
    assert isinstance(sd, dict) and all(isinstance(v, torch.Tensor) for v in sd.values())  # no metadata inside
    h = hashlib.sha256()
    for k, v in sd.items():
        h.update(k.encode())
        h.update(str(v.dtype).encode())
        h.update(str(tuple(v.shape)).encode())
        h.update(v.contiguous().numpy().tobytes())
    assert h.hexdigest() == SHIPPED_WEIGHTS_SHA256[path]
    pol, meta = MaskedPolicy.load(path)
    assert meta["args"]["action_set"] in ("paper", "extended", "extended-need") and "global_step" in meta
    x = np.random.default_rng(0).normal(size=(64, pol.obs_dim))
    lg = NumpyActor(pol).logits(x)
    ref = pol.actor(torch.from_numpy(x.astype(np.float32))).detach().numpy()
    assert lg.shape == (64, N_ACTIONS)
    np.testing.assert_allclose(lg, ref, rtol=1e-5, atol=1e-5)


def test_shipped_pino_operator_is_weights_only():
    from vega_core.pino.train import CHECKPOINT, load_operator

    ck = torch.load(CHECKPOINT, map_location="cpu", weights_only=True)
    assert set(ck) == {"operator", "state_dict"}
    assert all(isinstance(v, int) for v in ck["operator"].values())
    assert load_operator() is not None
