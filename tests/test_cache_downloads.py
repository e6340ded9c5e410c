"""Issue 16 section 6 (c, d, e): every fallback download is checksum-verified (the Travel Mapping archive
fallback included), the OSM fixtures are mirror-only, user OSM URLs are https-only unless allowed.

No test touches the network: downloads go to a localhost HTTP server serving files built from the real mirror,
and ``_download`` is wrapped to fail on any other host.
"""

from __future__ import annotations

import functools
import gzip
import http.server
import io
import random
import shutil
import tarfile
import threading
import urllib.request
from dataclasses import replace
from pathlib import Path

import pytest

from vega_core.data import sources
from vega_core.data.sources import (
    SOURCES,
    TM_COMMIT,
    SourceError,
    archive_content_sha256,
    fetch_file,
    fetch_osm_url,
    sha256_file,
)
from vega_core.graph import build as gb

PREFIX = f"HighwayData-{TM_COMMIT}/"


@pytest.fixture
def local_only(monkeypatch):
    """Fail any download that is not from localhost / a local file."""
    real = sources._download
    calls: list[str] = []

    def guarded(url, dest, label, *a, **kw):
        assert url.startswith(("http://127.0.0.1:", "https://127.0.0.1:", "file://")), url
        calls.append(url)
        return real(url, dest, label, *a, **kw)

    monkeypatch.setattr(sources, "_download", guarded)
    return calls


@pytest.fixture
def server(tmp_path):
    """A localhost HTTP server over ``tmp_path / 'www'``; ``/redirect/PATH`` answers 302 to ``/PATH``."""
    root = tmp_path / "www"
    root.mkdir()
    hits: list[str] = []

    class Handler(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

        def do_GET(self):
            hits.append(self.path)
            if self.path.startswith("/redirect/"):
                self.send_response(302)
                self.send_header("Location", self.path[len("/redirect"):])
                self.end_headers()
                return
            super().do_GET()

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(root)))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        yield root, f"http://127.0.0.1:{httpd.server_address[1]}", hits
    finally:
        httpd.shutdown()
        httpd.server_close()


def _github_archive(mirror: Path, out: Path, mutate=None, seed: int = 0) -> Path:
    """A stand-in for GitHub's ``archive/<commit>.tar.gz`` built from the real mirror tarball: every member under
    ``HighwayData-<commit>/``, in another order, plus upstream files the mirror packaging leaves out."""
    src = mirror / SOURCES["tm-core"].files[0].mirror
    members = []
    with tarfile.open(src) as tf:
        for m in tf:
            if m.isfile():
                members.append((m.name, tf.extractfile(m).read()))
    members += [("hwy_data/DEU/deua/deu.a001.wpt", b"A1 http://www.openstreetmap.org/?lat=53.5&lon=10.0\n"),
                ("hwy_data/_systems/deua.csv", b"System;Region;Route\n"), ("updates.csv", b"x\n"),
                ("hwy_data/FRA/frad/fra.d001.wpt", b"X http://www.openstreetmap.org/?lat=48.0&lon=2.0\n")]
    if mutate is not None:
        members = mutate(members)
    random.Random(seed).shuffle(members)
    with tarfile.open(out, "w:gz", compresslevel=1, format=tarfile.PAX_FORMAT,
                      pax_headers={"comment": TM_COMMIT}) as tf:
        for name, data in members:
            ti = tarfile.TarInfo(PREFIX + name)
            ti.size = len(data)
            tf.addfile(ti, io.BytesIO(data))
    return out


def _tm_src(url: str):
    src = SOURCES["tm-core"]
    return replace(src, files=(replace(src.files[0], url=url),))


def test_tm_archive_fallback_is_verified_and_repacked(tmp_path, monkeypatch, mirror, server, local_only):
    from vega_core.data.travelmapping import read_tm_tarball

    root, base, _ = server
    sf = SOURCES["tm-core"].files[0]
    assert archive_content_sha256(mirror / sf.mirror, sf.members) == sf.content_sha256  # the mirror's own digest
    _github_archive(mirror, root / "good.tar.gz")
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    src = _tm_src(f"{base}/good.tar.gz")
    p = fetch_file(src)
    assert archive_content_sha256(p, sf.members) == sf.content_sha256
    marker = p.with_name(p.name + ".upstream")
    assert marker.is_file() and sf.content_sha256 in marker.read_text()
    with tarfile.open(p) as tf:
        names = {m.name for m in tf if m.isfile()}
    with tarfile.open(mirror / sf.mirror) as tf:
        assert names == {m.name for m in tf if m.isfile()}  # exactly the mirror packaging's members
    fr = ("fraa", "frasf", "fran")
    a, b = read_tm_tarball(p, systems=fr), read_tm_tarball(mirror / sf.mirror, systems=fr)

    def by_route(t):
        return {r: (t.lat_deg[t.route_id == i].tolist(), t.lon_deg[t.route_id == i].tolist())
                for i, r in enumerate(t.routes)}

    assert by_route(a) == by_route(b)
    n_calls = len(local_only)
    assert fetch_file(src, verify_existing=True) == p and len(local_only) == n_calls  # verified, reused
    # corrupted later (same size): the member digest fails on the next verified use and it is fetched again
    raw = bytearray(p.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    p.write_bytes(bytes(raw))
    assert fetch_file(src, verify_existing=True) == p and len(local_only) == n_calls + 1
    assert archive_content_sha256(p, sf.members) == sf.content_sha256
    # a graph builds from the repacked tarball, identical to the one built from the mirror
    monkeypatch.setenv("VEGA_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(sources, "SOURCES", {**SOURCES, "tm-core": src})
    saved = dict(gb._MEMO)
    gb.clear_memo()
    with monkeypatch.context() as m:  # the DEM grids as local copies (no mirror below; itur may not be installed)
        m.setenv("VEGA_MIRROR", str(mirror))
        from vega_core.terrain.dem import GRID_SPECS

        for spec in GRID_SPECS:
            fetch_file(spec.source)
    try:
        g = gb.build_region("fr", chargers="none", quiet=True)
        monkeypatch.setenv("VEGA_MIRROR", str(mirror))
        monkeypatch.setenv("VEGA_CACHE", str(tmp_path / "cache2"))
        monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data2"))
        gb.clear_memo()
        ref = gb.build_region("fr", chargers="none", quiet=True)
    finally:
        gb._MEMO.clear()
        gb._MEMO.update(saved)
    assert g.n_nodes == ref.n_nodes and g.n_edges == ref.n_edges and g.content_hash() == ref.content_hash()


def _flip_one_wpt(members):
    out = []
    done = False
    for name, data in members:
        if not done and name.startswith("hwy_data/") and "/fraa/" in name:
            data = data.replace(b"lat=4", b"lat=5", 1)
            done = True
        out.append((name, data))
    assert done
    return out


def _inject_route(members):
    return members + [("hwy_data/FRA/fraa/fra.a999.wpt", b"X http://www.openstreetmap.org/?lat=48.0&lon=2.0\n")]


def _drop_one(members):
    i = next(i for i, (n, _) in enumerate(members) if n.endswith(".wpt"))
    return members[:i] + members[i + 1:]


@pytest.mark.parametrize("mutate, msg", [(_flip_one_wpt, "content checksum"), (_inject_route, "content checksum"),
                                         (_drop_one, "content checksum"), ("truncate", "unreadable|truncated")],
                         ids=["one-byte", "extra-route", "missing-route", "truncated"])
def test_tampered_tm_archive_is_refused_and_leaves_nothing(tmp_path, monkeypatch, mirror, server, local_only,
                                                           mutate, msg):
    root, base, _ = server
    arc = root / "bad.tar.gz"
    if mutate == "truncate":
        _github_archive(mirror, arc)
        arc.write_bytes(arc.read_bytes()[: arc.stat().st_size // 2])
    else:
        _github_archive(mirror, arc, mutate=mutate)
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    with pytest.raises(SourceError, match=msg):
        fetch_file(_tm_src(f"{base}/bad.tar.gz"))
    assert local_only  # it was downloaded, then refused
    assert [p for p in (tmp_path / "data").rglob("*") if p.is_file()] == []


def test_a_fallback_without_checksum_is_never_downloaded(tmp_path, monkeypatch, server, local_only):
    _, base, hits = server
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    src = SOURCES["tm-core"]
    no_digest = replace(src, files=(replace(src.files[0], url=f"{base}/x.tar.gz", content_sha256=None),))
    with pytest.raises(SourceError, match="no checksum is known"):
        fetch_file(no_digest)
    eu = SOURCES["sc-eu-2026"]
    no_sha = replace(eu, files=(replace(eu.files[0], url=f"{base}/x.json", sha256=None),))
    with pytest.raises(SourceError, match="no sha256 is known"):
        fetch_file(no_sha)
    assert hits == [] and local_only == []


def test_osm_fixtures_are_mirror_only(tmp_path, monkeypatch, mirror, local_only):
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    sf = SOURCES["osm-fixtures"].file("monaco_osrm.osm.pbf")
    p = fetch_file("osm-fixtures", sf.name)  # from the mirror, verified by its pinned sha256
    assert sha256_file(p) == sf.sha256 == sha256_file(mirror / sf.mirror)
    p.unlink()
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    with pytest.raises(SourceError, match="mirror-only.*VEGA_MIRROR"):
        fetch_file("osm-fixtures", sf.name)
    with pytest.raises(ValueError, match="mirror-only"):
        gb.normalize_region("osm:valhalla_harrisburg.osm.pbf")
    assert local_only == []
    # a corrupt mirror copy fails its sha256
    bad = tmp_path / "mirror"
    (bad / "osm").mkdir(parents=True)
    data = bytearray((mirror / sf.mirror).read_bytes())
    data[1000] ^= 0xFF
    (bad / sf.mirror).write_bytes(bytes(data))
    monkeypatch.setenv("VEGA_MIRROR", str(bad))
    with pytest.raises(SourceError, match="sha256"):
        fetch_file("osm-fixtures", sf.name)
    assert not list((tmp_path / "data").rglob("*.pbf*"))


def test_user_osm_urls_are_https_only_unless_allowed(tmp_path, monkeypatch, mirror, server, local_only, capsys):
    from vega_core.cli import main

    root, base, hits = server
    (root / "osm").mkdir()
    shutil.copyfile(mirror / "osm" / "monaco_osrm.osm.pbf", root / "osm" / "monaco_osrm.osm.pbf")
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    monkeypatch.delenv("VEGA_ALLOW_HTTP", raising=False)
    url = f"{base}/osm/monaco_osrm.osm.pbf"
    with pytest.raises(SourceError, match="plain http.*https://"):
        fetch_osm_url(url)
    assert main(["data", "fetch", url]) == 2
    assert "plain http" in capsys.readouterr().err
    assert hits == [] and not (tmp_path / "data" / "osm" / "monaco_osrm.osm.pbf").exists()
    for bad in ("ftp://example.org/a.osm.pbf", "https://example.org/", "monaco.osm.pbf"):
        with pytest.raises(SourceError, match="not a URL of an OSM extract"):
            fetch_osm_url(bad)
    # explicitly allowed: the download is the real extract, recorded with its sha256
    p = fetch_osm_url(url, allow_http=True)
    want = sha256_file(mirror / "osm" / "monaco_osrm.osm.pbf")
    assert sha256_file(p) == want and want in p.with_name(p.name + ".source.json").read_text()
    p.unlink()
    assert main(["data", "fetch", url, "--allow-http"]) == 0  # the CLI flag
    assert sha256_file(p) == want
    p.unlink()
    monkeypatch.setenv("VEGA_ALLOW_HTTP", "1")
    p = fetch_osm_url(f"{base}/redirect/osm/monaco_osrm.osm.pbf")  # http -> http redirect: allowed with http
    assert sha256_file(p) == want
    g = gb.build_region("osm:monaco_osrm.osm.pbf", chargers="none", quiet=True)
    assert g.n_nodes > 100


def test_redirect_from_https_to_http_is_refused():
    h = sources._NoDowngradeRedirect(allow_http=False)
    req = urllib.request.Request("https://example.org/a.osm.pbf")
    with pytest.raises(SourceError, match="refused redirect"):
        h.redirect_request(req, None, 302, "Found", {}, "http://example.org/a.osm.pbf")
    with pytest.raises(SourceError, match="refused redirect"):
        h.redirect_request(req, None, 302, "Found", {}, "file:///etc/passwd")
    ok = h.redirect_request(req, None, 302, "Found", {}, "https://mirror.example.org/a.osm.pbf")
    assert ok.full_url == "https://mirror.example.org/a.osm.pbf"
    lax = sources._NoDowngradeRedirect(allow_http=True)
    assert lax.redirect_request(req, None, 302, "Found", {}, "http://example.org/b").full_url.startswith("http://")


def test_archive_digest_refuses_unsafe_members(tmp_path):
    arc = tmp_path / "evil.tar.gz"
    with tarfile.open(arc, "w:gz") as tf:
        for name in ("systems.csv", "systems.csv"):  # duplicate: which one would the reader see?
            ti = tarfile.TarInfo(name)
            ti.size = 1
            tf.addfile(ti, io.BytesIO(b"x"))
    with pytest.raises(SourceError, match="duplicate"):
        archive_content_sha256(arc, ("systems.csv",))
    arc2 = tmp_path / "link.tar.gz"
    with tarfile.open(arc2, "w:gz") as tf:
        ti = tarfile.TarInfo("regions.csv")
        ti.type, ti.linkname = tarfile.SYMTYPE, "/etc/passwd"
        tf.addfile(ti)
    with pytest.raises(SourceError, match="not a regular file"):
        archive_content_sha256(arc2, ("regions.csv",))
    plain = tmp_path / "x.gz"
    plain.write_bytes(gzip.compress(b"not a tar"))
    with pytest.raises(SourceError, match="unreadable"):
        archive_content_sha256(plain, ("*",))
