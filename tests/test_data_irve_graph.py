"""Issue 26: the IRVE file in the France graph (``--chargers irve`` / ``all``), on the real data; the default
``fr`` graph (the 2026 Tesla list) is unchanged."""

from __future__ import annotations

import csv
import gzip
import io
import json

import numpy as np
import pytest

from vega_core.data.chargers import (
    TESLA_CONNECTORS,
    charger_choices,
    load_chargers,
    read_sites_json,
    resolve_chargers,
    tesla_connectors,
)
from vega_core.data.irve import CCS2, CHADEMO, NACS, OTHER, TESLA_DEDUPE_RADIUS_M, connector_names
from vega_core.data.sources import SOURCES, SourceError, download_record, fetch_file, source_identity
from vega_core.geo import EARTH_RADIUS_KM, unit_xyz
from vega_core.graph import load_region
from vega_core.graph.road_graph import RoadGraph

#: the default fr graph before issue 26 part 2 (2026-08-03 EU list, FR 263 sites: 247 attached, 16 > 5 km)
TESLA_FR_CHARGERS = 247


@pytest.fixture(scope="module")
def graph_all(mirror):
    return load_region("fr", chargers="all", quiet=True)


def _pairs_within(lat, lon, m: float) -> set[tuple[int, int]]:
    from scipy.spatial import cKDTree

    return cKDTree(unit_xyz(lat, lon)).query_pairs(2.0 * np.sin(m / 1000.0 / EARTH_RADIUS_KM / 2.0))


def test_source_is_registered_public_daily(mirror):
    s = SOURCES["irve-fr"]
    (f,) = s.files
    assert s.availability == "public-daily" and not s.pinned and f.url_changes
    assert f.url == "https://www.data.gouv.fr/fr/datasets/r/8bb0a6e2-1016-42ba-aaee-f72f55c82e9f"
    assert f.mirror == "chargers/fr_irve_statique_2026-04-09.csv.gz"
    assert (mirror / f.mirror).stat().st_size == f.size and f.sha256.startswith("511926f8")
    assert "Etalab 2.0" in s.licence and "changes daily" in s.origin and "2026-04-09" in s.description


def test_choices_resolve_and_bad_ones_list_the_choices():
    assert resolve_chargers("fr", None) == "irve-fr+sc-eu-2026"  # the default: every DC network
    assert resolve_chargers("fr", "irve") == "irve-fr"
    assert resolve_chargers("fr", "ALL") == "irve-fr+sc-eu-2026"
    assert resolve_chargers("fr", "2022") == "sc-csv-2022" and resolve_chargers("fr", "2026") == "sc-eu-2026"
    assert resolve_chargers("fr", "tesla") == "sc-eu-2026"  # the Superchargers alone
    assert {"irve", "all", "tesla", "2022", "2026", "none"} <= set(charger_choices("fr"))
    with pytest.raises(ValueError, match=r"unknown charger source 'teslas'.*tesla, irve, all.*none"):
        resolve_chargers("fr", "teslas")
    with pytest.raises(ValueError, match="covers fr only.*choices for us"):
        resolve_chargers("us", "all")
    with pytest.raises(ValueError, match="unknown charger source"):
        load_region("fr", chargers="every")


def test_tesla_lists_get_network_and_connectors_by_rule(mirror):
    eu = read_sites_json(mirror / "chargers/eu_superchargers_2026-08-03.json")
    us = read_sites_json(mirror / "chargers/us_superchargers_2026-07-24.json")
    assert set(eu.network) == set(us.network) == {"Tesla"}
    assert set(eu.connectors.tolist()) == {CCS2} and set(us.connectors.tolist()) == {NACS}
    assert all(i.startswith("supercharge.info:") for i in eu.station_id)
    assert tesla_connectors("JP") == NACS and not tesla_connectors("JP") & CHADEMO
    assert tesla_connectors("CN") == OTHER and tesla_connectors("DE") == CCS2 and TESLA_CONNECTORS["KR"] == 0
    jp = load_chargers("sc-csv-2022", ("JP",))  # the name repair keeps the new fields
    assert len(jp) == len(jp.network) == jp.connectors.size and set(jp.connectors.tolist()) == {NACS}


def test_all_has_every_network_and_each_supercharger_once(graph_all, mirror):
    g = graph_all
    c = g.charger_node.size
    assert c > 5000
    assert len(g.charger_network) == c == g.charger_connectors.size == len(g.charger_station_id) == len(g.charger_name)
    assert all(g.charger_network) and (g.charger_connectors > 0).mean() > 0.99
    nets = g.networks()
    assert len(nets) > 50 and sum(nets.values()) == c
    for n in ("Power Dot", "Izivia", "Lidl", "Ionity", "Fastned", "TotalEnergies", "Tesla"):
        assert nets[n] > 0, n
    merge = g.meta["charger_merge"]
    assert merge["irve_tesla_deduped"] == 247 and merge["tesla_list_sites"] == 263
    assert merge["sites"] == 263 + 8087 - 247 == g.meta["charger_sites_considered"]
    # each Supercharger once: no IRVE Tesla site within 300 m of a Tesla-list site
    t = np.flatnonzero(np.array(g.charger_network) == "Tesla")
    sc = set(read_sites_json(mirror / "chargers/eu_superchargers_2026-08-03.json").in_country("FR").name)
    listed = np.array([g.charger_name[i] in sc for i in t])  # a site of the Tesla list (else an IRVE one)
    assert listed.sum() == 247 and (~listed).sum() == g.networks()["Tesla"] - 247  # 247 of 263 attached
    pairs = _pairs_within(g.charger_lat_deg[t], g.charger_lon_deg[t], TESLA_DEDUPE_RADIUS_M)
    # the only Tesla pairs that close are distinct sites of one motorway (both sides): Aix-en-Provence
    # Beaumanoir / Val de l'Arc, Manissieux / Saint-Priest, l'Abis / Granier, Châteauvillain Val Marnay / Orges
    assert len(pairs) <= 4
    for a, b in pairs:
        assert g.charger_name[t[a]] != g.charger_name[t[b]]
        assert listed[a] == listed[b]  # never a list site and an IRVE copy of it
    # the list sites that IRVE also has carry its station id
    assert sum(g.charger_station_id[i].startswith("FRTSL") for i in t) > 200


def test_irve_alone(mirror):
    g = load_region("fr", chargers="irve", quiet=True)
    assert g.charger_node.size > 5000 and g.meta["charger_source"] == "irve-fr"
    assert g.networks()["Tesla"] > 200 and "charger_merge" not in g.meta
    irve = g.meta["charger_irve"]
    assert irve["snapshot"]["date"] == "2026-04-09" and irve["snapshot"]["sha256"] == SOURCES["irve-fr"].files[0].sha256
    assert irve["counts"]["sites"] == 8087 and irve["downloaded"] is None  # the mirror's snapshot
    assert set(connector_names(int(np.bitwise_or.reduce(g.charger_connectors)))) >= {"CCS2", "CHAdeMO", "Type 2"}


def test_default_fr_graph_is_every_network_and_tesla_alone_unchanged(graph_fr, graph_fr_tesla, graph_all):
    assert graph_fr is graph_all and graph_fr.meta["charger_source"] == "irve-fr+sc-eu-2026"
    g = graph_fr_tesla
    assert g.meta["charger_source"] == "sc-eu-2026" and g.charger_node.size == TESLA_FR_CHARGERS
    assert g.meta["chargers_unattached"] == 16 and g.networks() == {"Tesla": TESLA_FR_CHARGERS}
    assert set(g.charger_connectors.tolist()) == {CCS2} and "charger_irve" not in g.meta


def test_info_reports_networks_counts_and_snapshot(graph_all, capsys):
    from vega_core.cli import main

    assert main(["data", "info", "fr", "--chargers", "all", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["chargers"] == graph_all.charger_node.size
    assert info["charger_networks"] == graph_all.networks() and info["charger_networks"]["Tesla"] > 250
    assert info["charger_irve"]["counts"]["skipped_bad_coords"] >= 0 and info["charger_irve"]["snapshot"]["date"]
    assert info["charger_merge"]["irve_tesla_deduped"] == 247 and info["charger_connectors"]["CCS2"] > 4000


def test_graph_fields_round_trip_and_default_for_hand_built_graphs(graph_all, tmp_path):
    p = graph_all.save(tmp_path / "g.npz")
    h = RoadGraph.load(p)
    assert h.charger_network == graph_all.charger_network and h.charger_station_id == graph_all.charger_station_id
    assert np.array_equal(h.charger_connectors, graph_all.charger_connectors)
    from vega_core.planners.synthetic import from_edges

    s = from_edges("synthetic", [45.0, 45.0], [5.0, 5.1], [0, 1], [1, 0], [8.0, 8.0], [100.0, 100.0], [1])
    assert s.charger_network == [] and s.charger_connectors.size == 0 and s.site_network(0) == ""
    assert s.site_connectors(0) == 0 and s.networks() == {}
    q = s.save(tmp_path / "s.npz")
    assert RoadGraph.load(q).content_hash() == s.content_hash()


def test_daily_public_download_is_checked_and_recorded(tmp_path, monkeypatch, mirror):
    """Without a mirror the public file (a newer daily CSV, plain) is downloaded, checked by its columns,
    gzipped, and its own sha256 and date recorded: the cache identity follows that file, not the pin."""
    from dataclasses import replace

    from vega_core.data import sources

    monkeypatch.delenv("VEGA_MIRROR", raising=False)
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    src = SOURCES["irve-fr"]
    sf = src.files[0]
    text = gzip.decompress((mirror / sf.mirror).read_bytes()).decode("utf-8-sig")
    head, first, rest = text.split("\n", 2)
    col = next(csv.reader([head])).index("date_maj")
    row = next(csv.reader([first]))
    row[col] = "2026-12-22"  # a later daily snapshot
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(row)
    daily = tmp_path / "daily.csv"
    daily.write_text(head + "\n" + buf.getvalue() + rest, encoding="utf-8")
    good = replace(src, files=(replace(sf, url=daily.as_uri()),))
    monkeypatch.setitem(sources.SOURCES, "irve-fr", good)
    p = fetch_file("irve-fr")
    rec = download_record("irve-fr")
    assert rec["date"] == "2026-12-22" and rec["url"] == daily.as_uri() and rec["sha256"] != sf.sha256
    assert gzip.decompress(p.read_bytes()) == daily.read_bytes()
    assert fetch_file("irve-fr", verify_existing=True) == p  # verified against its record, not the pin
    assert source_identity("irve-fr").endswith(f"{rec['sha256']}:downloaded")
    # another format is refused and leaves nothing
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    monkeypatch.setitem(sources.SOURCES, "irve-bad", replace(src, key="irve-bad",
                                                             files=(replace(sf, url=bad.as_uri()),)))
    with pytest.raises(SourceError, match="missing columns"):
        fetch_file("irve-bad")
    assert not list((tmp_path / "data").glob("irve-bad/*"))


def test_merge_keeps_the_list_record_and_fills_what_it_lacks():
    """A Tesla list site without stalls/kW takes them from the IRVE copy within 300 m; another network's site
    next to it stays; an IRVE Tesla site far from the list stays."""
    from vega_core.data.chargers import ChargerSites, merge_irve_tesla
    from vega_core.data.irve import TYPE2, IrveSites

    irve = IrveSites(lat_deg=np.array([45.0, 45.0005, 46.0]), lon_deg=np.array([5.0, 5.0, 5.0]),
                     kw=np.array([250.0, 150.0, 250.0]), stalls=np.array([12, 4, 8], np.int32),
                     connectors=np.array([CCS2 | TYPE2, CCS2, CCS2], np.int32), n_stations=np.ones(3, np.int32),
                     network=["Tesla", "Ionity", "Tesla"], operator=["Tesla", "Ionity", "Tesla"],
                     name=["SC A (IRVE)", "Ionity A", "SC far"], station_id=["FRTSLP1", "FRIONE1", "FRTSLP9"],
                     is_tesla=np.array([True, False, True]), counts={"sites": 3}, snapshot={"date": "2026-04-09"})
    tesla = ChargerSites(["SC A"], np.array([45.001]), np.array([5.0]), np.zeros(1, np.int32),
                         np.zeros(1, np.float32), ["FR"], network=["Tesla"], connectors=np.array([CCS2], np.int32),
                         station_id=["supercharge.info:1"])
    m = merge_irve_tesla(irve, tesla)
    assert m.name == ["SC A", "Ionity A", "SC far"] and m.network == ["Tesla", "Ionity", "Tesla"]
    assert m.stalls.tolist() == [12, 4, 8] and m.kw.tolist() == [250.0, 150.0, 250.0]
    assert m.connectors[0] == CCS2 | TYPE2 and m.station_id[0] == "FRTSLP1" and m.lat_deg[0] == 45.001
    assert m.info["merge"]["irve_tesla_deduped"] == 1 and m.info["merge"]["tesla_stalls_filled"] == 1
    assert m.info["counts"] == {"sites": 3} and m.per_network() == {"Tesla": 2, "Ionity": 1}
