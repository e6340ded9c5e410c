"""Issue 32, the inputs a hostile user gives: a bad row never aborts a batch, implausible values are refused,
and a worker count is bounded (each case failed before its fix)."""

from __future__ import annotations

import warnings

import pytest

from vega_core.batch.pairs import read_pairs
from vega_core.planners.options import PlanOptions
from vega_core.vehicles.load import load_vehicle


def test_jsonl_with_a_byte_order_mark_reads_its_first_row(tmp_path):
    p = tmp_path / "bom.jsonl"
    p.write_bytes("\ufeff".encode() + b'{"from": "Paris", "to": "Lyon"}\n{"from": "Lyon", "to": "Nice"}\n')
    rows = read_pairs(p)
    assert [r.error for r in rows] == ["", ""] and rows[0].origin == "Paris"


def test_bad_jsonl_rows_become_error_rows_and_the_rest_is_read(tmp_path):
    p = tmp_path / "bad.jsonl"
    deep = "[" * 100_000 + "]" * 100_000
    p.write_text('{"from": "Paris", "to": "Lyon", "soc": ' + "9" * 401 + "}\n"
                 + '{"from": "Paris", "to": "Lyon", "x": ' + deep + "}\n"
                 + '{"from": "Lyon", "to": "Nice"}\n')
    rows = read_pairs(p)
    assert len(rows) == 3 and rows[0].error and rows[1].error and not rows[2].error
    assert "9" * 100 not in rows[0].error  # the message names the problem, not the whole value


def test_csv_huge_cell_is_an_error_row_and_a_repeated_column_is_refused(tmp_path):
    p = tmp_path / "big.csv"
    p.write_text("from,to\n\"" + "x" * 200_000 + "\",Lyon\nParis,Lyon\n")
    rows = read_pairs(p)
    assert rows[0].error and not rows[-1].error and rows[-1].origin == "Paris"
    dup = tmp_path / "dup.csv"
    dup.write_text("from,to,to\nParis,Lyon,Nice\n")
    with pytest.raises(ValueError, match="more than once"):
        read_pairs(dup)


def test_implausible_overhead_and_empty_or_symbol_vehicle_names_are_refused():
    with pytest.raises(ValueError, match="stop overhead"):
        PlanOptions(stop_overhead_min=1e9)
    assert PlanOptions(stop_overhead_min=60.0).stop_overhead_min == 60.0
    with pytest.raises(ValueError, match="empty vehicle name"):
        load_vehicle("")
    with pytest.raises(ValueError, match="no letters or digits"):
        load_vehicle("\U0001f697")
    assert load_vehicle(None).name == load_vehicle("model3-pino").name


def test_local_workers_are_capped_at_the_cores(mirror, tmp_path):
    from vega_core.batch.runner import default_workers, run_batch

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = run_batch([("48.86,2.35", "48.80,2.13")], region="fr", planners=("dijkstra",),
                        workers=default_workers() + 50, progress=False)
    assert res.workers <= default_workers()
    assert any("this machine runs" in str(x.message) for x in w)
