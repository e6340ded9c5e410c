"""Issue 16 section 6 (a, b): graph meta under a hash, and stale partial files swept (never a live writer's)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from vega_core.graph import GraphCacheError, RoadGraph, build_region, load_region
from vega_core.graph import build as gb
from vega_core.paths import STALE_AGE_S, is_stale_partial, pid_alive, sweep_stale


def _rewrite_meta(path, edit) -> None:
    """Rewrite the cached graph's meta JSON (arrays untouched, so the content hash still passes)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(bytes(arrays["meta_json"]).decode())
    edit(meta)
    arrays["meta_json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def test_edited_graph_meta_is_detected_and_rebuilt(tmp_cache):
    """Editing meta.region (or any meta field) of a real cached graph no longer relabels trips silently."""
    g = build_region("fr", quiet=True)
    path = gb.cache_path("fr")
    assert g.meta["meta_sha256"] == gb.meta_digest(RoadGraph.load(path).meta)
    gb.check_cached_meta(RoadGraph.load(path), g.region, path)  # the fresh entry passes

    def relabel(m):
        m["region"] = "jp"

    def recompute(m):  # relabel and forge the meta hash too: still not this entry's region
        m["region"] = "jp"
        m["meta_sha256"] = gb.meta_digest(m)

    def other_field(m):
        m["chargers"] = 0

    def drop_hash(m):
        del m["meta_sha256"]

    for edit, msg in ((relabel, "meta hash"), (recompute, "belongs to region 'jp'"), (other_field, "meta hash"),
                      (drop_hash, "no meta hash")):
        _rewrite_meta(path, edit)
        loaded = RoadGraph.load(path)  # arrays intact: the content hash alone does not see it
        with pytest.raises(GraphCacheError, match=msg):
            gb.check_cached_meta(loaded, "fr", path)
        gb.clear_memo()
        with pytest.warns(UserWarning, match=msg):
            g2 = load_region("fr", quiet=True)
        assert g2.region == "fr" and g2.meta["region"] == "fr" and g2.meta["chargers"] == g.meta["chargers"]
        assert g2.content_hash() == g.meta["content_hash"]
        gb.check_cached_meta(RoadGraph.load(path), "fr", path)  # rebuilt entry is sound again


def test_graph_of_another_region_under_this_name_is_rebuilt(tmp_cache):
    fr = build_region("fr", quiet=True)
    jp_path = gb.build_region("jp", quiet=True) and gb.cache_path("jp")
    fr_path = gb.cache_path("fr")
    fr_path.write_bytes(jp_path.read_bytes())  # a whole valid entry, copied under the wrong name
    gb.clear_memo()
    with pytest.warns(UserWarning, match="belongs to region 'jp'"):
        g = load_region("fr", quiet=True)
    assert g.region == "fr" and g.n_nodes == fr.n_nodes


def _old(path, age_s: float = 2 * STALE_AGE_S) -> None:
    t = time.time() - age_s
    os.utime(path, (t, t))


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_sweep_stale_partials_rules(tmp_path):
    dead = _dead_pid()
    assert not pid_alive(dead) and pid_alive(os.getpid())
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        files = {
            f"a.json.part{dead}": True,          # its process is gone
            f"b.json.part{live.pid}": False,     # a live process is writing it
            f"c.json.part{os.getpid()}": False,  # ours
            "d.npz.tmp": False,                  # fresh .tmp: maybe being written
            "e.npz.tmp": True,                   # not written to for 2 h
            f"f.json.part{live.pid}-old": False,  # not a partial name
            "keep.json": False,
            "keep.json.lock": False,
        }
        for n in files:
            (tmp_path / n).write_bytes(b"x")
        _old(tmp_path / "e.npz.tmp")
        (tmp_path / f"g.json.part{live.pid}").write_bytes(b"x")
        _old(tmp_path / f"g.json.part{live.pid}")  # live PID but idle for 2 h: a reused PID, stale
        files[f"g.json.part{live.pid}"] = True
        (tmp_path / "sub.tmp").mkdir()
        files["sub.tmp"] = False  # directories are never touched
        for n, stale in files.items():
            assert is_stale_partial(tmp_path / n) == stale, n
        removed = {p.name for p in sweep_stale(tmp_path)}
        assert removed == {n for n, stale in files.items() if stale}
        assert all((tmp_path / n).exists() for n, stale in files.items() if not stale)
    finally:
        live.kill()
        live.wait()


def test_fetch_sweeps_stale_downloads_of_real_sources(tmp_path, monkeypatch, mirror):
    from vega_core.data.sources import SOURCES, fetch_file, sha256_file

    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    d = tmp_path / "data" / "sc-eu-2026"
    d.mkdir(parents=True)
    name = SOURCES["sc-eu-2026"].files[0].name
    dead = d / f"{name}.part{_dead_pid()}"
    dead.write_bytes((mirror / SOURCES["sc-eu-2026"].files[0].mirror).read_bytes()[:1000])  # killed mid-copy
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        busy = d / f"{name}.part{live.pid}"
        busy.write_bytes(b"being written")
        p = fetch_file("sc-eu-2026")
        assert sha256_file(p) == SOURCES["sc-eu-2026"].files[0].sha256
        assert not dead.exists() and busy.exists()
    finally:
        live.kill()
        live.wait()


def test_build_sweeps_killed_build_tmp_but_not_a_live_one(tmp_cache):
    """A killed build's ``.npz.tmp`` goes (its lock is free); one whose entry is locked by a live build stays."""
    out = gb.cache_path("fr")
    out.parent.mkdir(parents=True, exist_ok=True)
    mine = out.with_name(out.name + ".tmp")
    mine.write_bytes(b"half a graph")  # SIGKILL mid-save of this very entry
    other = out.with_name("jp-000000000000.npz.tmp")
    other.write_bytes(b"half a graph")  # another entry, nobody building it
    busy_entry = out.with_name("us-111111111111.npz")
    busy = busy_entry.with_name(busy_entry.name + ".tmp")
    busy.write_bytes(b"being written")
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, sys, time\n"
        f"f = open({str(busy_entry) + '.lock'!r}, 'w'); fcntl.flock(f, fcntl.LOCK_EX)\n"
        "print('locked', flush=True); time.sleep(60)\n")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        g = build_region("fr", quiet=True)
        assert g.region == "fr" and out.is_file()
        assert not mine.exists() and not other.exists()
        assert busy.exists()  # a live build holds its lock
    finally:
        holder.kill()
        holder.wait()
    assert busy in gb.sweep_graph_partials()  # its builder is gone now
