"""IRVE static charge points -> DC sites (vega_core.data.irve): the real 2026-04-09 file and synthetic edge
cases."""

from __future__ import annotations

import csv
import gzip
import hashlib

import numpy as np
import pytest

from vega_core.data.irve import (
    CCS2,
    CHADEMO,
    METRO_BBOX,
    OTHER,
    TESLA_DEDUPE_RADIUS_M,
    TYPE2,
    TYPE_EF,
    IrveSites,
    alias_network,
    connector_names,
    dedupe_against,
    masks_to_names,
    network_name,
    normalise_name,
    read_irve,
)

IRVE = "chargers/fr_irve_statique_2026-04-09.csv.gz"

#: the 40 columns of the IRVE statique schema, in the file's order
HEADER = (
    "nom_amenageur siren_amenageur contact_amenageur nom_operateur contact_operateur telephone_operateur "
    "nom_enseigne id_station_itinerance id_station_local nom_station implantation_station adresse_station "
    "code_insee_commune coordonneesXY nbre_pdc id_pdc_itinerance id_pdc_local puissance_nominale "
    "prise_type_ef prise_type_2 prise_type_combo_ccs prise_type_chademo prise_type_autre gratuit "
    "paiement_acte paiement_cb paiement_autre tarification condition_acces reservation horaires "
    "accessibilite_pmr restriction_gabarit station_deux_roues raccordement num_pdl date_mise_en_service "
    "observations date_maj cable_t2_attache"
).split()

SUM_SKIPPED = ("skipped_bad_coords", "skipped_overseas", "skipped_bad_kw", "points_ac", "points_dc")


def _row(sid: str, lon: float | str, lat: float | None = None, kw: float | str = 150, *,
         op: str = "Acme Charge", brand: str | None = None, name: str | None = None, ccs: bool = True,
         chademo: bool = False, t2: bool = False, ef: bool = False, other: bool = False,
         date: str = "2026-01-02") -> dict[str, str]:
    xy = lon if isinstance(lon, str) else f"[{lon}, {lat}]"
    b = {True: "true", False: "false"}
    r = dict.fromkeys(HEADER, "")
    r.update(nom_operateur=op, nom_amenageur=op, nom_enseigne=op if brand is None else brand,
             id_station_itinerance=sid, nom_station=name or f"Station {sid}", coordonneesXY=xy,
             puissance_nominale=str(kw), prise_type_combo_ccs=b[ccs], prise_type_chademo=b[chademo],
             prise_type_2=b[t2], prise_type_ef=b[ef], prise_type_autre=b[other], date_maj=date, nbre_pdc="1")
    return r


def _write(tmp_path, rows, name="irve.csv.gz"):
    p = tmp_path / name
    with gzip.open(p, "wt", encoding="utf-8", newline="") as f:
        w = csv.DictWriter(f, fieldnames=HEADER, quoting=csv.QUOTE_MINIMAL)
        w.writeheader()
        w.writerows(rows)
    return p


def _accounted(c: dict[str, int]) -> None:
    assert c["rows"] == sum(c[k] for k in SUM_SKIPPED), c
    assert c["stations"] == c["no_dc"] + c["merged"] + c["sites"], c
    assert c["stations_dc"] == c["stations"] - c["no_dc"], c
    assert c["skipped_bad_kw"] == sum(v for k, v in c.items() if k.startswith("skipped_kw_")), c


@pytest.fixture(scope="module")
def real(mirror) -> IrveSites:
    return read_irve(mirror / IRVE)


# --- the real file ------------------------------------------------------------------------------------------


def test_real_header_is_the_schema(mirror):
    with gzip.open(mirror / IRVE, "rt", encoding="utf-8", newline="") as f:
        assert next(csv.reader(f)) == HEADER


def test_real_counts(real):
    c = real.counts
    _accounted(c)
    assert c["rows"] == 63_120
    assert 14_000 <= c["stations"] <= 14_459  # 14,459 ids in the file, a few lost with their skipped rows
    assert 8_500 <= c["stations_dc"] <= 9_500  # README: about 9,000 DC stations (2026-04-09: 9,098)
    assert 500 <= c["merged"] <= 2_000  # Allego, IECharge, ... give each charger its own station id
    assert 7_000 <= c["sites"] == len(real) <= 9_000
    assert c["points_dc"] > 30_000 and c["no_dc"] > 4_000
    assert c["fixed_w_as_kw"] >= 1 and c["fixed_swapped_coords"] >= 1 and c["skipped_bad_coords"] >= 1
    assert c["skipped_bad_kw"] <= 10 and c["skipped_overseas"] == 0  # this export is metropolitan only


def test_real_snapshot(real, mirror):
    s = real.snapshot
    assert s["date"] == "2026-04-09" and s["rows"] == 63_120
    assert s["source"] == "fr_irve_statique_2026-04-09.csv.gz"
    assert s["sha256"] == hashlib.sha256((mirror / IRVE).read_bytes()).hexdigest()


def test_real_sites_are_dc_and_in_france(real):
    fast = (real.connectors & (CCS2 | CHADEMO)) != 0
    assert np.all((real.kw >= 50) | fast)
    assert np.all(np.isfinite(real.kw)) and real.kw.max() <= 1000 and real.kw.min() >= 1
    assert np.all(real.stalls >= 1) and real.stalls.sum() == real.counts["points_dc"]
    lat0, lat1, lon0, lon1 = METRO_BBOX
    assert np.all((real.lat_deg >= lat0) & (real.lat_deg <= lat1))
    assert np.all((real.lon_deg >= lon0) & (real.lon_deg <= lon1))
    assert len(real.network) == len(real.operator) == len(real.name) == len(real.station_id) == len(real)
    assert all(real.network) and all(real.station_id)
    assert len(set(real.station_id)) == len(real)


def test_real_tesla_sites(real):
    t = real.is_tesla
    assert 200 <= t.sum() <= 400  # 262 on 2026-04-09
    assert np.all(real.connectors[t] & CCS2)
    assert all(real.network[i] == "Tesla" for i in np.flatnonzero(t))
    assert all(real.operator[i] == "Tesla" for i in np.flatnonzero(t))
    assert real.kw[t].min() >= 100


def test_real_top_networks(real):
    per = real.per_network()
    assert sum(per.values()) == len(real)
    assert list(per.values()) == sorted(per.values(), reverse=True)
    top = list(per)[:30]
    for net in ("Tesla", "Ionity", "TotalEnergies", "Electra", "Fastned", "Power Dot", "Allego", "Izivia"):
        assert net in top, (net, top)
    # no spelling variant of a big network survives next to its alias
    keys = [normalise_name(n) for n in per]
    assert len(keys) == len(set(keys))
    assert not any(k.startswith(("tesla ", "ionity ", "totalenergies ", "allego ", "electra ")) for k in keys)


def test_real_tesla_dedupe_against_supercharger_list(real, mirror):
    import json

    eu = json.loads((mirror / "chargers/eu_superchargers_2026-08-03.json").read_text())["sites"]
    fr = [s for s in eu if s["cc"] == "FR"]
    dup = dedupe_against(real, [s["lat"] for s in fr], [s["lon"] for s in fr], TESLA_DEDUPE_RADIUS_M,
                         candidates=real.is_tesla)
    assert not np.any(dup & ~real.is_tesla)
    assert dup.sum() >= 0.9 * real.is_tesla.sum()  # 247 of 262 on these vintages


# --- names ------------------------------------------------------------------------------------------------


def test_normalise_and_aliases():
    assert normalise_name("  IONITY   GmbH ") == "ionity"
    assert normalise_name("Sorégies SAS") == "soregies"
    for raw in ("TESLA", "Tesla", "Tesla France", "tesla sas"):
        assert network_name(raw, "") == "Tesla"
    for raw in ("IONITY GmbH", "Ionity", "IONITY Maison Dieu"):
        assert alias_network(raw) == "Ionity"
    assert alias_network("Acme Charge") is None
    # brand is the station name / a number / an unknown host -> the operator's network
    assert network_name("Allego - Auchan Aix", "Allego", "Allego - Auchan Aix") == "Allego"
    assert network_name("Electra Bron - Novotel", "Electra", "Electra Bron - Novotel") == "Electra"
    assert network_name("1032", "IZIVIA", "Somewhere") == "Izivia"
    assert network_name("Howdens", "ZEENCO e-mobility", "Howdens Lyon") == "Zeenco"
    # a brand of its own (no alias) is kept; the operator is used when the brand is no brand
    assert network_name("Ecocharge77", "Bouygues Energies & Services", "Melun") == "Ecocharge77"
    assert network_name("Rue X 3", "Acme Charge SAS", "Rue X 3") == "Acme Charge"


def test_connector_names():
    assert connector_names(CCS2 | TYPE2) == ["CCS2", "Type 2"]
    assert connector_names(0) == []
    assert masks_to_names(np.array([CHADEMO, TYPE_EF | OTHER])) == [["CHAdeMO"], ["E/F", "other"]]


# --- synthetic files --------------------------------------------------------------------------------------


def test_merge_one_station_per_charger(tmp_path):
    lat, lon = 45.0, 5.0
    d = 1e-4  # ~8 m in latitude
    rows = [
        _row("FRACMP1", lon, lat, 150, op="ACME CHARGE SAS"),
        _row("FRACMP2", lon, lat + d, 300, op="Acme Charge", t2=True),
        _row("FRACMP3", lon + d, lat + d, 50, op="acme charge", chademo=True),
        _row("FROTHP1", lon, lat, 100, op="Other Net"),  # same place, another network: its own site
        _row("FRACMP4", lon + 0.01, lat, 150, op="Acme Charge"),  # 790 m away: its own site
    ]
    s = read_irve(_write(tmp_path, rows))
    _accounted(s.counts)
    assert s.counts["stations"] == 5 and s.counts["merged"] == 2 and len(s) == 3
    i = s.station_id.index("FRACMP1")
    assert s.stalls[i] == 3 and s.n_stations[i] == 3 and s.kw[i] == 300
    assert connector_names(s.connectors[i]) == ["CCS2", "CHAdeMO", "Type 2"]
    assert s.network[i] == "Acme Charge" and s.operator[i] == "ACME CHARGE SAS"
    assert abs(s.lat_deg[i] - (lat + 2 * d / 3)) < 1e-9
    assert s.per_network() == {"Acme Charge": 2, "Other Net": 1}
    # without the merge every station id is a site
    assert len(read_irve(_write(tmp_path, rows, "b.csv.gz"), merge_radius_m=0)) == 5


def test_unit_errors(tmp_path):
    rows = [
        _row("S1", 2.0, 48.0, 150000),  # W as kW -> 150 kW
        _row("S1", 2.0, 48.0, 22, ccs=False, t2=True),
        _row("S2", 2.1, 48.0, 5e9),  # still > 1000 kW after / 1000: skipped
        _row("S3", 2.2, 48.0, 0),
        _row("S4", 2.3, 48.0, ""),
        _row("S5", 2.4, 48.0, "nan"),
        _row("S6", 2.5, 48.0, 0.0001),
        _row("S7", 2.6, 48.0, -50),
    ]
    s = read_irve(_write(tmp_path, rows))
    c = s.counts
    _accounted(c)
    assert c["fixed_w_as_kw"] == 1 and s.kw.tolist() == [150.0] and s.stalls.tolist() == [1]
    assert s.connectors[0] == CCS2 | TYPE2  # the AC point's socket counts for the site
    kinds = ("skipped_kw_too_high", "skipped_kw_nonpositive", "skipped_kw_nan", "skipped_kw_too_low")
    assert [c[k] for k in kinds] == [1, 2, 2, 1]
    assert c["skipped_bad_kw"] == 6 and c["points_dc"] == 1 and c["points_ac"] == 1


def test_bad_coordinates(tmp_path):
    rows = [
        _row("OK", 2.35, 48.85),
        _row("NAN", "[nan, nan]"),
        _row("ZERO", 0, 0),
        _row("TEXT", "somewhere in Lyon"),
        _row("EMPTY", ""),
        _row("ONE", "[2.35]"),
        _row("FAR", -43.9, 59.8),  # Greenland: neither France nor a swap
        _row("RUN", 55.45, -20.9),  # La Réunion: overseas
        _row("SWAP", "[43.4868, 5.3559]", kw=300),  # [lat, lon] near Aix-en-Provence: swapped back
    ]
    s = read_irve(_write(tmp_path, rows))
    c = s.counts
    _accounted(c)
    assert c["skipped_bad_coords"] == 6 and c["skipped_overseas"] == 1 and c["fixed_swapped_coords"] == 1
    assert sorted(s.station_id) == ["OK", "SWAP"]
    i = s.station_id.index("SWAP")
    assert (s.lat_deg[i], s.lon_deg[i]) == (43.4868, 5.3559)


def test_dc_rule_and_no_dc_dropped(tmp_path):
    rows = [
        _row("AC", 2.0, 47.0, 22, ccs=False, t2=True),  # AC only: dropped
        _row("AC", 2.0, 47.0, 7.4, ccs=False, ef=True),
        _row("HP", 2.1, 47.0, 60, ccs=False, other=True),  # >= 50 kW without a DC socket is DC
        _row("CH", 2.2, 47.0, 25, ccs=False, chademo=True),  # a CHAdeMO socket is DC at any power
        _row("TS", 2.3, 47.0, 250, op="Tesla", brand="TESLA"),
    ]
    s = read_irve(_write(tmp_path, rows))
    _accounted(s.counts)
    assert s.counts["no_dc"] == 1 and s.counts["points_ac"] == 2 and s.station_id == ["HP", "CH", "TS"]
    assert s.kw.tolist() == [60.0, 25.0, 250.0]
    assert s.is_tesla.tolist() == [False, False, True] and s.network[2] == "Tesla"
    assert s.snapshot["date"] == "2026-01-02" and s.snapshot["rows"] == 5


def test_dedupe_against_synthetic(tmp_path):
    rows = [_row("T1", 2.0, 48.0, 250, op="Tesla"), _row("T2", 3.0, 48.0, 250, op="Tesla"),
            _row("X1", 2.0005, 48.0, 150, op="Acme")]  # ~37 m from T1
    s = read_irve(_write(tmp_path, rows))
    other_lat, other_lon = [48.0009], [2.0]  # 100 m north of T1
    assert dedupe_against(s, other_lat, other_lon, 150).tolist() == [True, False, True]
    only_tesla = dedupe_against(s, other_lat, other_lon, 150, candidates=s.is_tesla)
    assert only_tesla.tolist() == [True, False, False]
    assert dedupe_against(s, other_lat, other_lon, 50).tolist() == [False, False, False]
    kept = s.select(~dedupe_against(s, other_lat, other_lon, 150, candidates=s.is_tesla))
    assert kept.station_id == ["T2", "X1"]
    assert not dedupe_against(s, [], [], 100).any()
    with pytest.raises(ValueError, match="radius_m"):
        dedupe_against(s, other_lat, other_lon, 0)


def test_errors(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="missing columns"):
        read_irve(p)
    with pytest.raises(ValueError, match="not found"):
        read_irve(tmp_path / "nope.csv.gz")
    plain = tmp_path / "plain.csv"  # an uncompressed file reads the same
    with open(plain, "w", encoding="utf-8", newline="") as f:
        w = csv.DictWriter(f, fieldnames=HEADER)
        w.writeheader()
        w.writerow(_row("P1", 2.0, 48.0))
    assert read_irve(plain).station_id == ["P1"]
