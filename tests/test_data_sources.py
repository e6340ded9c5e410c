"""Sources: the table, fetching from the mirror with size/sha256 verification, clear errors."""

from __future__ import annotations

import shutil

import pytest

from vega_core.data import sources
from vega_core.data.sources import SOURCES, SourceError, fetch, fetch_file, get_source, sha256_file


def test_source_table_covers_the_issue(mirror):
    for key in ("tm-core", "tm-usa", "mlit-jp", "sc-allsites-2021", "sc-csv-2022", "sc-us-2026", "sc-eu-2026",
                "osm-fixtures"):
        s = SOURCES[key]
        assert s.origin and s.files
        for f in s.files:
            # every file is pinned by size + sha256, and is either mirror-only (no url) or has an https url
            # whose download is verified: the same file by sha256, another packaging by its member digest
            assert f.url is None or f.url.startswith("https://")
            assert f.size is not None and f.sha256 is not None
            assert f.url_is_same_file or (f.content_sha256 and f.members)
            assert (mirror / f.mirror).is_file(), f.mirror
            assert (mirror / f.mirror).stat().st_size == f.size
    assert all(f.url is None for f in SOURCES["osm-fixtures"].files)  # mirror-only
    assert "MIRROR-ONLY" in SOURCES["osm-fixtures"].description
    assert sources.TM_COMMIT in SOURCES["tm-usa"].origin
    with pytest.raises(ValueError, match="unknown source"):
        get_source("nope")


def test_fetch_copies_from_the_mirror_and_verifies(tmp_path, monkeypatch, mirror):
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    (p,) = fetch("sc-eu-2026")
    assert p.is_file() and sha256_file(p) == SOURCES["sc-eu-2026"].files[0].sha256
    assert fetch_file("sc-eu-2026") == p  # present: reused


def test_corrupt_or_missing_mirror_file_leaves_nothing(tmp_path, monkeypatch, mirror):
    bad_mirror = tmp_path / "mirror"
    sf = SOURCES["sc-csv-2022"].files[0]
    (bad_mirror / sf.mirror).parent.mkdir(parents=True)
    shutil.copyfile(mirror / sf.mirror, bad_mirror / sf.mirror)
    with open(bad_mirror / sf.mirror, "r+b") as f:  # same size, one flipped byte
        f.seek(100)
        b = f.read(1)
        f.seek(100)
        f.write(bytes([b[0] ^ 0xFF]))
    monkeypatch.setenv("VEGA_MIRROR", str(bad_mirror))
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    with pytest.raises(SourceError, match="sha256"):
        fetch_file("sc-csv-2022")
    with pytest.raises(SourceError, match="not in VEGA_MIRROR"):
        fetch_file("sc-eu-2026")
    left = [p for p in (tmp_path / "data").rglob("*") if p.is_file()]
    assert left == []


def test_truncated_local_file_is_fetched_again(tmp_path, monkeypatch, mirror):
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    p = fetch_file("sc-eu-2026")
    p.write_bytes(p.read_bytes()[:1000])
    assert fetch_file("sc-eu-2026").stat().st_size == SOURCES["sc-eu-2026"].files[0].size


def test_offline_without_mirror_gives_clear_error(tmp_path, monkeypatch):
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    monkeypatch.setattr(sources, "_download", lambda url, dest, label: (_ for _ in ()).throw(OSError("offline")))
    with pytest.raises(SourceError, match="VEGA_MIRROR"):
        fetch_file("sc-eu-2026")
    assert not any((tmp_path / "data").rglob("*.json"))


def test_download_with_checksum(tmp_path, monkeypatch, mirror):
    from dataclasses import replace

    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    src = SOURCES["sc-eu-2026"]
    sf = src.files[0]
    good = replace(src, files=(replace(sf, url=(mirror / sf.mirror).as_uri()),))
    p = fetch_file(good)
    assert sha256_file(p) == sf.sha256
    bad = replace(src, key="sc-eu-bad", files=(replace(sf, url=(mirror / "chargers/us_superchargers_2026-07-24.json")
                                                       .as_uri()),))
    with pytest.raises(SourceError, match="bytes, expected"):
        fetch_file(bad)
    assert not (tmp_path / "data" / "sc-eu-bad" / sf.name).exists()


def test_cli_fetch_and_osm_url(tmp_path, monkeypatch, mirror, capsys):
    from vega_core.cli import main
    from vega_core.graph import build_region

    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    assert main(["data", "fetch", "sc-eu-2026"]) == 0
    assert "eu_superchargers_2026-08-03.json" in capsys.readouterr().out
    assert main(["data", "fetch"]) == 2
    assert main(["data", "fetch", "nope"]) == 2
    url = (mirror / "osm" / "monaco_osrm.osm.pbf").as_uri()
    assert main(["data", "fetch", url]) == 0
    assert (tmp_path / "data" / "osm" / "monaco_osrm.osm.pbf").is_file()
    g = build_region("osm:monaco_osrm.osm.pbf", quiet=True)
    assert g.meta["source_file"] == "monaco_osrm.osm.pbf"
    assert str(tmp_path) in g.region
    assert main(["data", "fetch", "https://example.org/not-osm.zip"]) == 2


def test_download_over_http(tmp_path, monkeypatch, mirror):
    """The real HTTP path (urllib, Content-Length, progress) against a localhost server: a good download is
    verified, a 404 and a truncated body raise SourceError and leave no file behind."""
    import functools
    import http.server
    import threading
    from dataclasses import replace

    class Handler(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):  # keep pytest output clean
            pass

        def do_GET(self):
            if self.path.startswith("/truncated/"):
                body = (mirror / self.path[len("/truncated/"):]).read_bytes()
                self.send_response(200)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body[: len(body) // 2])  # the server drops the rest
                self.close_connection = True
                return
            super().do_GET()

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(mirror)))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{httpd.server_address[1]}"
    try:
        monkeypatch.delenv("VEGA_MIRROR", raising=False)
        monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
        src = SOURCES["sc-eu-2026"]
        sf = src.files[0]
        p = fetch_file(replace(src, files=(replace(sf, url=f"{base}/{sf.mirror}"),)))
        assert sha256_file(p) == sf.sha256
        for key, url, msg in (("sc-eu-404", f"{base}/no/such/file.json", "cannot download.*404"),
                              ("sc-eu-cut", f"{base}/truncated/{sf.mirror}", "cannot download|bytes, expected")):
            with pytest.raises(SourceError, match=msg):
                fetch_file(replace(src, key=key, files=(replace(sf, url=url),)))
            assert not list((tmp_path / "data").glob(f"{key}/*"))
    finally:
        httpd.shutdown()
        httpd.server_close()


def test_drive_logs_are_sources_with_public_origins(tmp_path, monkeypatch, mirror, capsys):
    """Issue 14: the Tesla and BMW drive logs are listed (``vega data sources``) and fetched (``--all``) like every
    source; the BMW trips, gzipped in the mirror and plain upstream, are verified by their uncompressed sha256."""
    import gzip
    import json
    from dataclasses import replace

    from vega_core.cli import main

    tesla, bmw = SOURCES["drive-tesla-model3"], SOURCES["drive-bmw-i3"]
    assert "SUNY-MEC-MEIC-Lab/EV-PINO@" in tesla.origin and "IEEE DataPort" in bmw.origin and len(bmw.files) == 47
    for f in tesla.files + bmw.files:
        assert (mirror / f.mirror).stat().st_size == f.size and f.url.startswith("https://raw.githubusercontent.com/")
    assert all(f.gzip_of_url and not f.url_is_same_file and f.url.endswith(".csv") for f in bmw.files)
    assert main(["data", "sources", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert {"drive-tesla-model3", "drive-bmw-i3"} <= set(listed)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    assert [p.name for p in fetch("drive-tesla-model3")] == [f.name for f in tesla.files]
    # the public download: the plain CSV, checked against the uncompressed sha256, gzipped, re-verifiable
    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    sf = bmw.files[0]
    plain = tmp_path / "TripA01.csv"
    plain.write_bytes(gzip.decompress((mirror / sf.mirror).read_bytes()))
    p = fetch_file(replace(bmw, files=(replace(sf, url=plain.as_uri()),)))
    assert gzip.decompress(p.read_bytes()) == plain.read_bytes()
    assert fetch_file(replace(bmw, files=(replace(sf, url=plain.as_uri()),)), verify_existing=True) == p
    plain.write_bytes(plain.read_bytes().replace(b";", b",", 1))  # one byte changed upstream
    bad = replace(bmw, key="drive-bmw-bad", files=(replace(sf, url=plain.as_uri()),))
    with pytest.raises(SourceError, match="content checksum"):
        fetch_file(bad)
    assert not (tmp_path / "data" / "drive-bmw-bad" / sf.name).exists()


def test_sources_say_where_they_come_from_and_what_needs_them(capsys):
    """Issue 29: each source says whether it has a pinned public origin (URL or package) or is mirror-only, and
    what stops working without it; the vehicle sources are needed by nothing at run time (the library ships)."""
    import json

    from vega_core.cli import main

    assert {k for k, s in SOURCES.items() if s.availability == "mirror-only"} == {
        "osm-fixtures", "vehicles-epa", "vehicles-open-ev-data", "cycles-epa"}
    assert {k for k, s in SOURCES.items() if s.availability == "package"} == {"dem-itu-5min", "dem-globe-30s"}
    assert all(s.availability in ("public", "public-daily", "package", "mirror-only") and s.without
               for s in SOURCES.values())
    # issue 26: the IRVE file's public origin is a new snapshot every day, so it is not pinned
    assert {k for k, s in SOURCES.items() if s.availability == "public-daily"} == {"irve-fr"}
    for k in ("vehicles-epa", "vehicles-open-ev-data", "charging-chargeprice"):
        assert SOURCES[k].without.startswith("nothing: the vehicle library ships with VEGA")
    for k in ("dem-globe-30s", "dem-srtm3-n44w072"):
        assert "falls back to the 5' grid" in SOURCES[k].without
    assert "vega pino estimate" in SOURCES["drive-tesla-model3"].without
    assert main(["data", "sources", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert list(listed) == list(SOURCES)
    for k, s in SOURCES.items():
        assert listed[k]["availability"] == s.availability and listed[k]["without"] == s.without
        assert listed[k]["pinned_origin"] is s.pinned is (s.availability not in ("mirror-only", "public-daily"))
        assert listed[k]["public_origin"] is (s.availability != "mirror-only")


def test_piped_sources_listing_is_one_whole_row_a_line(tmp_path):
    """Piped (not a terminal): one line per source, whole keys and texts, nothing wrapped (COLUMNS=40)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "COLUMNS": "40", "VEGA_CACHE": str(tmp_path / "cache")}
    env.pop("VEGA_MIRROR", None)  # the listing needs no data
    r = subprocess.run([sys.executable, "-m", "vega_core.cli", "data", "sources"], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split()[:2] == ["key", "availability"] and len(lines) == len(SOURCES) + 1
    for line, s in zip(lines[1:], SOURCES.values(), strict=True):
        assert line.split()[:2] == [s.key, s.availability]
        assert " ".join(s.without.split()) in line and " ".join(s.origin.split()) in line
        assert not line.endswith(" ")
