"""Issue 29: the real drive logs come through their sources (mirror or download), not from VEGA_MIRROR alone."""

from __future__ import annotations

from pathlib import Path

from vega_core.energy import climate
from vega_core.pino import train


def test_drive_logs_come_through_their_sources(mirror, tmp_path, monkeypatch):
    monkeypatch.setenv("VEGA_DATA", str(tmp_path / "data"))
    trips = train.bmw_files()
    in_mirror = sorted((Path(mirror) / "driving" / "bmw_i3").glob("Trip*.csv*"))
    assert [p.name for p in trips] == [p.name for p in in_mirror] and len(trips) >= 40
    assert all(p.is_relative_to(tmp_path / "data") for p in trips)  # fetched into the data folder
    assert [p.name for p in climate.bmw_trip_files()] == [p.name for p in trips]
    assert [p.name for p in climate.bmw_trip_files(Path(mirror))] == [p.name for p in trips]  # --mirror still
    log = train.tesla_log()
    assert log.duration_s > 900
