"""Travel Mapping .wpt parsing and tarball reading (synthetic archives + the real tarball)."""

from __future__ import annotations

import io
import tarfile

import numpy as np
import pytest

from vega_core.data.travelmapping import CONUS_REGIONS, parse_wpt, read_tm_tarball

WPT = (b"I-5_S +X1 http://www.openstreetmap.org/?lat=34.323918&lon=-118.501303\n"
       b"+X2 http://www.openstreetmap.org/?lat=34.333734&lon=-118.505236\r\n"
       b"\n"
       b"CA14 http://www.openstreetmap.org/?lat=34.335955&lon=-118.508025\n")


def test_parse_wpt_keeps_hidden_points_in_order():
    lat, lon, skipped = parse_wpt(WPT)
    np.testing.assert_allclose(lat, [34.323918, 34.333734, 34.335955])
    np.testing.assert_allclose(lon, [-118.501303, -118.505236, -118.508025])
    assert skipped == 0


def test_parse_wpt_bad_lines():
    assert parse_wpt(b"junk line\n" + WPT)[2] == 1
    with pytest.raises(ValueError, match="malformed"):
        parse_wpt(b"no url here\n")
    with pytest.raises(ValueError, match="range"):
        parse_wpt(b"A http://x/?lat=95.0&lon=1.0\n")


def _tar(path, files: dict[str, bytes]):
    with tarfile.open(path, "w:xz") as tf:
        for name, data in files.items():
            ti = tarfile.TarInfo(name)
            ti.size = len(data)
            tf.addfile(ti, io.BytesIO(data))


def test_read_tarball_filters_systems_and_regions(tmp_path):
    p = tmp_path / "tm.tar.xz"
    _tar(p, {"systems.csv": "\ufeffSystem;CountryCode;Name;Color;Tier;Level\nusai;USA;I;b;1;active\n".encode(),
             "hwy_data/CA/usai/ca.i005.wpt": WPT,
             "hwy_data/HI/usai/hi.h001.wpt": WPT,
             "hwy_data/CA/usaca/ca.ca014.wpt": WPT})
    r = read_tm_tarball(p, systems={"usai"}, regions=CONUS_REGIONS)
    assert r.routes == [("CA", "usai", "ca.i005")]
    assert r.lat_deg.size == 3 and (r.route_id == 0).all()
    assert r.systems["usai"]["tier"] == 1
    with pytest.raises(ValueError, match="no Travel Mapping routes"):
        read_tm_tarball(p, systems={"fraa"})


def test_corrupt_tarball_is_a_clear_error(tmp_path, mirror):
    src = mirror / "roads/travelmapping/tm_core_usa_fra_jpn.tar.xz"
    bad = tmp_path / "tm.tar.xz"
    bad.write_bytes(src.read_bytes()[: 200_000])
    with pytest.raises(ValueError, match="unreadable|corrupt"):
        read_tm_tarball(bad)


def test_real_core_tarball_france(mirror):
    r = read_tm_tarball(mirror / "roads/travelmapping/tm_core_usa_fra_jpn.tar.xz", systems={"fraa", "fran", "frasf"})
    assert {s for _, s, _ in r.routes} == {"fraa", "fran", "frasf"}
    distinct = np.unique(np.round(np.stack([r.lat_deg, r.lon_deg], 1) * 1e6).astype(np.int64), axis=0)
    assert 7000 < distinct.shape[0] < 9000  # data README: France core about 7.5k waypoints
    assert r.systems["fraa"]["country"] == "FRA"
