"""OSM ingestion: maxspeed parsing, oneway handling, real extracts (Harrisburg, Monaco, Liechtenstein)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from vega_core.data.osm import OSM_CLASSES, default_speed_kmh, guess_country, parse_maxspeed
from vega_core.graph import build_region


@pytest.mark.parametrize("value,kmh", [("55 mph", 88.51392), ("55mph", 88.51392), ("50", 50.0), ("80 km/h", 80.0),
                                       ("FR:rural", 80.0), ("FR:urban", 50.0), ("DE:motorway", 130.0),
                                       ("50;70", 50.0), ("walk", 6.0), ("none", 140.0), ("100,5", 100.5),
                                       ("signals", None), ("", None), (None, None), ("XX:foo", None)])
def test_parse_maxspeed(value, kmh):
    got = parse_maxspeed(value)
    assert (got is None) if kmh is None else got == pytest.approx(kmh)


def test_defaults_and_country_guess():
    assert guess_country(40.26, -76.88) == "US"
    assert guess_country(43.73, 7.42) == "MC"
    assert guess_country(-33.9, 151.2) == ""
    assert default_speed_kmh("motorway", "FR") == 130
    assert default_speed_kmh("primary", "") == default_speed_kmh("primary", "ZZ")


SYNTH = """<?xml version='1.0' encoding='UTF-8'?>
<osm version="0.6">
  <node id="1" lat="48.000" lon="2.000"/><node id="2" lat="48.010" lon="2.000"/>
  <node id="3" lat="48.010" lon="2.010"/><node id="4" lat="48.000" lon="2.010"/>
  <node id="5" lat="48.020" lon="2.010"/><node id="6" lat="48.030" lon="2.010"/>
  <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><tag k="highway" v="primary"/><tag k="maxspeed" v="55 mph"/></way>
  <way id="11"><nd ref="3"/><nd ref="4"/><tag k="highway" v="trunk"/><tag k="oneway" v="yes"/><tag k="maxspeed" v="FR:rural"/></way>
  <way id="12"><nd ref="1"/><nd ref="4"/><tag k="highway" v="primary"/><tag k="oneway" v="-1"/></way>
  <way id="13"><nd ref="3"/><nd ref="5"/><tag k="highway" v="primary_link"/></way>
  <way id="14"><nd ref="5"/><nd ref="6"/><tag k="highway" v="residential"/></way>
</osm>
"""


def test_synthetic_osm_oneway_and_speeds(tmp_path):
    p = tmp_path / "synth.osm"
    p.write_text(SYNTH)
    g = build_region(f"osm:{p}", chargers="none", quiet=True)
    assert g.meta["road_classes"] == list(OSM_CLASSES)
    assert g.n_nodes == 5  # node 6 only on a residential way (dropped)
    node = {k: g.nearest_node(lat, lon)[0] for k, (lat, lon) in
            {1: (48.0, 2.0), 2: (48.01, 2.0), 3: (48.01, 2.01), 4: (48.0, 2.01), 5: (48.02, 2.01)}.items()}
    edges = {(int(u), int(v)): (float(s), int(c)) for u, v, s, c in
             zip(g.edge_source, g.indices, g.speed_kmh, g.road_class, strict=True)}
    # way 11 is oneway 3->4, way 12 is oneway=-1 so only 4->1
    assert (node[3], node[4]) in edges and (node[4], node[3]) not in edges
    assert (node[4], node[1]) in edges and (node[1], node[4]) not in edges
    assert edges[(node[1], node[2])][0] == pytest.approx(88.5, abs=0.05)
    assert edges[(node[2], node[1])][0] == pytest.approx(88.5, abs=0.05)
    assert edges[(node[3], node[4])][0] == pytest.approx(80.0)
    assert edges[(node[4], node[1])][0] == pytest.approx(default_speed_kmh("primary", "FR"))
    assert OSM_CLASSES[edges[(node[3], node[5])][1]] == "primary_link"


def test_harrisburg_mph_and_oneway(mirror):
    import osmium

    path = mirror / "osm" / "valhalla_harrisburg.osm.pbf"
    g = build_region(f"osm:{path}", quiet=True)
    assert np.any(np.isclose(g.speed_kmh, 88.5, atol=0.05)), "55 mph maxspeeds must come out as 88.5 km/h"
    # every road edge must be allowed by some way's direction; 55 mph ways give 88.5 km/h edges. Charging
    # stations are nodes of their own, joined by two-way "access" legs (no OSM way): checked apart
    access = np.asarray(g.road_class) == g.meta["road_classes"].index("access")
    legs = set(zip(g.edge_source[access].tolist(), g.indices[access].tolist(), strict=True))
    site = g.is_site_node
    assert g.meta["chargers"] >= 1 and len(legs) == 2 * int(site.sum())
    assert all(site[a] != site[b] and (b, a) in legs for a, b in legs)  # site <-> road, both ways
    assert g.meta["charger_split_nodes"] == 0  # no road edge split here: every road node is an OSM node
    key = set(zip(g.edge_source[~access].tolist(), g.indices[~access].tolist(), strict=True))
    speed = dict(zip(zip(g.edge_source.tolist(), g.indices.tolist(), strict=True), g.speed_kmh.tolist(), strict=True))
    allowed: set[tuple[int, int]] = set()
    oneway_pairs: list[tuple[int, int]] = []
    n_55 = 0
    for w in osmium.FileProcessor(str(path), osmium.osm.NODE | osmium.osm.WAY).with_locations():
        if not w.is_way() or w.tags.get("highway") not in OSM_CLASSES:
            continue
        pts = [(n.lat, n.lon) for n in w.nodes if n.location.valid()]
        nodes, d = g.nearest_node(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
        one = w.tags.get("oneway") == "yes" or (w.tags.get("oneway") is None and w.tags.get("highway") == "motorway")
        for a, b, da, db in zip(nodes.tolist()[:-1], nodes.tolist()[1:], d[:-1], d[1:], strict=True):
            if da > 1e-6 or db > 1e-6:
                continue
            allowed.add((a, b))
            if not one:
                allowed.add((b, a))
            elif (a, b) in key:
                oneway_pairs.append((a, b))
            if w.tags.get("maxspeed") == "55 mph" and (a, b) in key:
                n_55 += 1
                assert speed[(a, b)] == pytest.approx(88.5, abs=0.05)
    assert key <= allowed, f"{len(key - allowed)} edges not allowed by any way's direction"
    assert n_55 > 20 and len(oneway_pairs) > 100
    assert sum((b, a) not in key for a, b in oneway_pairs) > 100  # one-way roads have one direction
    assert g.meta["oneway_edges"] > 0
    ncomp, _ = connected_components(g.to_scipy(), directed=True, connection="strong")
    assert ncomp == 1


@pytest.mark.parametrize("name", ["monaco_osrm.osm.pbf", "valhalla_liechtenstein-latest.osm.pbf"])
def test_real_fixture_builds_connected_graph(mirror, name):
    g = build_region(f"osm:{mirror / 'osm' / name}", quiet=True)
    assert g.n_nodes > 50
    ncomp, _ = connected_components(g.to_scipy(), directed=True, connection="strong")
    assert ncomp == 1
    assert np.all(g.length_km > 0) and np.all((g.speed_kmh >= 5) & (g.speed_kmh <= 140))
    assert g.meta["speed_defaults_country"] in ("MC", "LI")


def test_missing_or_bad_osm_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        build_region(f"osm:{tmp_path / 'nope.osm.pbf'}", quiet=True)
    bad = tmp_path / "bad.osm.pbf"
    bad.write_bytes(b"this is not a pbf file at all" * 10)
    with pytest.raises(ValueError):
        build_region(f"osm:{bad}", quiet=True)
