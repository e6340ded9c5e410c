"""The charger filter (issue 26): ``PlanOptions.networks`` / ``exclude_networks`` / ``min_kw`` / ``min_stalls`` /
``connectors`` and the car's own plugs, applied in one place (:mod:`vega_core.planners.charger_filter`, from
``simulate.conditions``) for every planner; ``vega plan --networks ...``.

Real data: the default fr graph (the 2026 Tesla list, CCS2 sites) and ``fr --chargers all`` (every French DC
network), both built from the mirror.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from vega_core import cli
from vega_core.data import irve
from vega_core.planners.api import plan_places
from vega_core.planners.charger_filter import charger_view, match_networks
from vega_core.planners.options import PlanOptions
from vega_core.planners.simulate import conditions
from vega_core.vehicles.load import load_vehicle

PLANNERS = ("optimal", "astar", "dijkstra", "vega")
LEAF = "nissan-leaf-sv-sl-plus-62-kwh-2022"  # CHAdeMO (and Type 1 AC: Type 2 in Europe)
TRIP = ("Paris", "Toulouse")


@pytest.fixture(scope="module")
def graph_all(mirror):
    from vega_core.graph import load_region

    return load_region("fr", chargers="all", quiet=True)


@pytest.fixture(scope="module")
def leaf():
    return load_vehicle(LEAF)


def sites_of(graph, trip) -> list[int]:
    """The charger site (row) of every stop of ``trip`` on ``graph``."""
    return [graph.charger_site_of_node[c["node"]] for c in trip.charges()]


# ------------------------------------------------------------------------------------------------ options
def test_options_defaults_and_validation():
    o = PlanOptions()
    assert (o.networks, o.exclude_networks, o.min_kw, o.min_stalls, o.connectors) == (None, (), 0.0, 0, None)
    o = PlanOptions(networks="Ionity, Fastned", exclude_networks=["Tesla"], connectors="ccs2,chademo", min_stalls=2.0)
    assert o.networks == ("Ionity", "Fastned") and o.exclude_networks == ("Tesla",)
    assert o.connectors == ("CCS2", "CHAdeMO") and o.min_stalls == 2 and isinstance(o.min_stalls, int)
    hash(o)  # still hashable (tuples)
    for bad, word in ((dict(min_kw=-1), "min_kw"), (dict(min_stalls=-1), "min_stalls"),
                      (dict(min_stalls=1.5), "min_stalls"), (dict(networks=""), "networks"),
                      (dict(networks=42), "networks"), (dict(connectors="usb"), "plug"),
                      (dict(connectors=math.nan), "connectors"), (dict(min_kw=math.inf), "min_kw")):
        with pytest.raises(ValueError, match=word):
            PlanOptions(**bad)


# ------------------------------------------------------------------------------------------------ the view
def test_defaults_same_graph_and_memoised(graph_fr_tesla, graph_all):
    m3 = load_vehicle()
    assert conditions(graph_fr_tesla, m3, PlanOptions())[0] is graph_fr_tesla  # every Tesla site fits a Model 3
    unknown = replace(m3, connectors=())
    assert conditions(graph_all, unknown, PlanOptions())[0] is graph_all  # unknown plugs: every site
    assert charger_view(graph_fr_tesla, m3, PlanOptions(min_kw=0, exclude_networks=())) is graph_fr_tesla
    v1 = conditions(graph_all, m3, PlanOptions(networks=("ionity",)))[0]
    v2 = conditions(graph_all, m3, PlanOptions(networks=("IONITY",)))[0]
    assert v1 is v2 and v1 is not graph_all  # memoised per filter
    assert v1.n_nodes == graph_all.n_nodes and v1.n_edges == graph_all.n_edges
    assert set(v1.charger_network) == {"Ionity"} and v1.charger_node.size == graph_all.networks()["Ionity"]
    assert v1.is_charger.sum() < graph_all.is_charger.sum()
    assert np.array_equal(v1.is_site_node, graph_all.is_site_node)  # a filtered site stays a station node
    flat = conditions(graph_all, m3, PlanOptions(networks=("ionity",), terrain=False))[0]
    assert not flat.has_terrain and set(flat.charger_network) == {"Ionity"}


def test_defaults_identical_plans(graph_fr_tesla):
    base = plan_places(graph_fr_tesla, *TRIP, "optimal", None, PlanOptions())
    again = plan_places(graph_fr_tesla, *TRIP, "optimal", None, PlanOptions(min_kw=0.0, min_stalls=0, exclude_networks=()))
    assert base.metrics()["total_h"] == again.metrics()["total_h"] and base.nodes == again.nodes
    assert all(c["network"] == "Tesla" and "CCS2" in c["connectors"] for c in base.charges())


def test_unknown_network_names_close_matches(graph_all, graph_fr_tesla):
    with pytest.raises(ValueError, match="did you mean Ionity") as e:
        plan_places(graph_all, *TRIP, "optimal", None, PlanOptions(networks=("Ionty",)))
    assert "Fastned" in str(e.value)  # the graph's networks are listed
    with pytest.raises(ValueError, match="unknown charging network 'Teslaa'"):
        plan_places(graph_fr_tesla, *TRIP, "astar", None, PlanOptions(exclude_networks=("Teslaa",)))
    assert match_networks(graph_all, ["power dot", "IONITY"]) == {"Power Dot", "Ionity"}


# ------------------------------------------------------------------------------------------------ plugs
def test_leaf_on_all_only_at_chademo_sites(graph_all, leaf):
    for pl in ("optimal", "dijkstra"):
        t = plan_places(graph_all, *TRIP, pl, leaf, PlanOptions())
        assert t.feasible, t.reason
        sites = sites_of(graph_all, t)
        assert sites
        for s in sites:
            m = graph_all.site_connectors(s)
            assert m == 0 or m & irve.CHADEMO, (pl, graph_all.charger_name[s], m)
        assert all("CHAdeMO" in c.get("connectors", ["CHAdeMO"]) for c in t.charges())


def test_leaf_on_tesla_graph_infeasible_with_plug_reason(graph_fr_tesla, leaf):
    for pl in PLANNERS:
        t = plan_places(graph_fr_tesla, *TRIP, pl, leaf, PlanOptions())
        assert not t.feasible and not t.charges(), pl
        assert "no charging site the car can plug into" in t.reason and "CHAdeMO" in t.reason, (pl, t.reason)
    # the same car told it has CCS2 (an adapter): the Tesla sites again
    t = plan_places(graph_fr_tesla, *TRIP, "optimal", leaf, PlanOptions(connectors=("CCS2",)))
    assert t.feasible and t.charges()


@pytest.mark.parametrize("planner", PLANNERS)
def test_every_planner_honours_the_filters(graph_all, planner):
    t = plan_places(graph_all, *TRIP, planner, None, PlanOptions(networks=("Ionity",)))
    assert t.feasible, t.reason
    assert t.charges() and {c["network"] for c in t.charges()} == {"Ionity"}
    assert {graph_all.site_network(s) for s in sites_of(graph_all, t)} == {"Ionity"}
    t = plan_places(graph_all, *TRIP, planner, None, PlanOptions(exclude_networks=("tesla",), min_kw=150))
    assert t.feasible, t.reason
    for s in sites_of(graph_all, t):
        assert graph_all.site_network(s) != "Tesla" and graph_all.charger_kw[s] >= 150


def test_min_stalls_and_nothing_left(graph_all):
    t = plan_places(graph_all, *TRIP, "optimal", None, PlanOptions(min_stalls=8))
    assert all(graph_all.charger_stalls[s] >= 8 for s in sites_of(graph_all, t))
    t = plan_places(graph_all, *TRIP, "astar", None, PlanOptions(min_kw=5000))
    assert not t.feasible and "no charging site passing the charger filters" in t.reason


# ------------------------------------------------------------------------------------------------ CLI
def test_cli_flags(capsys):
    rc = cli.main(["plan", "--region", "fr", "--chargers", "all", "--from", "Paris", "--to", "Toulouse",
                   "--networks", "ionity,fastned", "--exclude-networks", "Fastned", "--min-kw", "150",
                   "--min-stalls", "2", "--connectors", "CCS2", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    d = json.loads(out)
    assert d["feasible"] and d["charges"] and {c["network"] for c in d["charges"]} == {"Ionity"}
    assert all(c["site_kw"] >= 150 and c["stalls"] >= 2 for c in d["charges"])
    o = d["options"]
    assert o["networks"] == ["ionity", "fastned"] and o["min_kw"] == 150 and o["connectors"] == ["CCS2"]
    rc = cli.main(["plan", "--region", "fr", "--chargers", "all", "--from", "Paris", "--to", "Toulouse",
                   "--networks", "Ionty"])
    _, err = capsys.readouterr()
    assert rc == 2 and "did you mean Ionity" in err and "Traceback" not in err
    rc = cli.main(["plan", "--region", "fr", "--from", "Paris", "--to", "Toulouse", "--connectors", "usb-c"])
    _, err = capsys.readouterr()
    assert rc == 2 and "unknown plug" in err
    rc = cli.main(["plan", "--region", "fr", "--chargers", "tesla", "--from", "Paris", "--to", "Toulouse",
                   "--vehicle", LEAF])
    out, err = capsys.readouterr()
    assert rc == 1 and "plug into" in out + err


def test_batch_flags(capsys, tmp_path):
    out = tmp_path / "rows.jsonl"
    argv = ["batch", "--region", "fr", "--chargers", "all", "--random", "1", "--seed", "1", "--min-km", "300",
            "--planner", "optimal", "--workers", "1", "--quiet", "--out", str(out)]
    rc = cli.main(argv + ["--exclude-networks", "Ionityy"])
    _, err = capsys.readouterr()
    assert rc == 2 and "did you mean Ionity" in err and not out.exists()  # before any row
    rc = cli.main(argv + ["--networks", "Ionity"])
    _, err = capsys.readouterr()
    assert rc == 0, err
    row = json.loads(out.read_text().splitlines()[0])
    assert row["status"] == "feasible", row


def test_own_plugs_are_checked_where_the_lists_state_sockets_only(graph_jp, leaf):
    """Japan's only network is the Tesla list (sockets by rule, no CHAdeMO network yet): without
    ``--connectors`` every site fits the Leaf (the same graph object, plans unchanged); with them the check runs."""
    assert charger_view(graph_jp, leaf, PlanOptions()) is graph_jp
    strict = charger_view(graph_jp, leaf, PlanOptions(connectors=("CHAdeMO",)))
    assert strict is not graph_jp and strict.charger_node.size < graph_jp.charger_node.size
