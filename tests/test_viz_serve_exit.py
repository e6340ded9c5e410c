"""``vega serve`` stops within seconds of SIGTERM / SIGINT, even while its planner warm-up is compiling kernels
and a tab is connected (it used to take 30-45 s: the exit waited for the warm-up's numba compile)."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest
from viz_standin import ws_tab

REPO = Path(__file__).resolve().parent.parent
EXIT_WITHIN_S = 5.0  #: the target is ~2 s; the rest is headroom for a loaded 2-core machine


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _signal_state(pid: int) -> str:
    """The process's blocked / ignored / caught signal masks (Linux), for the message of a process that hangs."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return ""
    return "\n" + " ".join(ln for ln in status.splitlines() if ln.startswith(("SigBlk", "SigIgn", "SigCgt", "SigPnd",
                                                                             "ShdPnd")))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_vega_serve_exits_within_seconds_of_a_signal(graph_fr, tmp_path, sig):
    port = _free_port()
    # an empty numba cache: the warm-up compiles every planner kernel (20-60 s), as on a first start
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    proc = subprocess.Popen([sys.executable, "-m", "vega_core.cli", "serve", "--region", "fr", "--port", str(port)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:  # (a thread: a server that never says "Open" must not hang the test)
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("Open http"):
                ready.set()

    threading.Thread(target=read, daemon=True).start()
    ws = None
    try:
        assert ready.wait(120), f"vega serve did not start: {''.join(lines)[-2000:]}"
        assert re.search(rf"http://localhost:{port}\b", lines[-1]), lines[-1]
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=20) as r:
            assert r.status == 200
        ws = ws_tab(port)
        ws.recv(timeout=20)  # the server talks to the tab: it is connected
        t0 = time.monotonic()
        proc.send_signal(sig)
        try:
            rc = proc.wait(60)
        except subprocess.TimeoutExpired:
            rc = None
            lines.append(_signal_state(proc.pid))
        took = time.monotonic() - t0
        print(f"vega serve exited {took:.2f} s after {sig.name}")
    finally:
        if ws is not None:
            ws.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert rc == 0, f"exit status {rc}: {''.join(lines)[-2000:]}"
    assert took <= EXIT_WITHIN_S, f"vega serve took {took:.1f} s to exit after {sig.name}: {''.join(lines)[-1500:]}"
