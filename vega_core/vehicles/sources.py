"""Readers of the vehicle-library sources: the rows exactly as the files give them, each with its row id.

Three sources feed the library (registered in :mod:`vega_core.data.sources`, fetched from ``VEGA_MIRROR`` or
their origin), plus the two EPA cycles of :mod:`vega_core.vehicles.cycles`:

==========================  ======================================================  ==========================
source key                  what a row gives                                        row id
==========================  ======================================================  ==========================
``vehicles-epa``            model year, make, model, drive, rated hp, equivalent     CSV line number (header
                            test weight (lb), coast-down A (lbf), B (lbf/mph),      = line 1) and the EPA test
                            C (lbf/mph^2)                                            vehicle id
``vehicles-open-ev-data``   make, model, year, variant, trim, Cd, curb kg, width     the record's ``src_file``
                            and height (mm), usable / gross kWh, DC / AC max (kW),  (unique)
                            WLTP range (km)
``charging-chargeprice``    brand, model, variant, release year, usable kWh, DC      the record's ``id`` (UUID)
                            max (kW), DC charging curve [(SoC %, kW)], whether the
                            curve is chargeprice's generic default
==========================  ======================================================  ==========================

Nothing is joined or converted here (units stay the files' own: lb, lbf, mph, mm); see
:mod:`vega_core.vehicles.join` and :mod:`vega_core.vehicles.roadload`.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

#: source keys (:data:`vega_core.data.sources.SOURCES`) of the library's inputs
EPA_SOURCE = "vehicles-epa"
OED_SOURCE = "vehicles-open-ev-data"
CP_SOURCE = "charging-chargeprice"
#: paths of the inputs inside the mirror (what a preset's ``sources`` cite)
EPA_FILE = "vehicles/epa_roadload_EV_MY2015-2024.csv"
OED_FILE = "vehicles/open-ev-data_flat.csv"
CP_FILE = "charging/chargeprice_open-ev-data_ev-data.json"


@dataclass(frozen=True)
class EpaRow:
    """One row of the EPA Test Car List (electric vehicles)."""

    line: int
    """CSV line number (the header is line 1)"""
    model_year: int
    manufacturer: str
    make: str
    model: str
    test_vehicle_id: str
    vehicle_type: str
    """``Car``, ``Truck`` or ``Both``"""
    drive: str
    """EPA drive-system description, e.g. ``All Wheel Drive``, ``2-Wheel Drive, Rear``"""
    rated_hp: float
    etw_lb: float
    """equivalent test weight, lb"""
    a_lbf: float
    """road-load target coefficient A, lbf"""
    b_lbf_mph: float
    """road-load target coefficient B, lbf/mph"""
    c_lbf_mph2: float
    """road-load target coefficient C, lbf/mph^2"""
    source_file: str
    """the EPA file the row comes from"""

    @property
    def config(self) -> tuple:
        """What makes two rows the same test configuration: year, make, model, drive, ETW."""
        return (self.model_year, self.make.casefold(), self.model.casefold(), self.drive, self.etw_lb)


@dataclass(frozen=True)
class OedRow:
    """One open-ev-data record (flattened). Missing values are None."""

    src_file: str
    make: str
    model: str
    year: int | None
    variant: str
    trim: str
    drag_cd: float | None
    curb_kg: float | None
    width_mm: float | None
    height_mm: float | None
    batt_net_kwh: float | None
    dc_max_kw: float | None
    ac_max_kw: float | None
    wltp_range_km: float | None = None
    """the WLTP range, km (the rating the European presets are validated against)"""
    batt_gross_kwh: float | None = None


@dataclass(frozen=True)
class CpRow:
    """One chargeprice record. ``curve`` is empty when the record has none."""

    id: str
    brand: str
    model: str
    variant: str
    release_year: int | None
    kind: str
    """``bev`` or ``phev``"""
    usable_kwh: float | None
    dc_max_kw: float | None
    curve: tuple[tuple[float, float], ...]
    """DC charging curve, (SoC %, kW) points"""
    default_curve: bool
    """True when chargeprice marks the curve as its generic default (not measured for this car)"""
    dc_ports: tuple[str, ...] = ()
    """chargeprice's ``dc_charger.ports`` (plug families: ``ccs``, ``chademo``, ``tesla_suc``, ``tesla_ccs``)"""
    ac_ports: tuple[str, ...] = ()
    """chargeprice's ``ac_charger.ports`` (``type1``, ``type2``: mostly the European version)"""

    @property
    def measured_curve(self) -> bool:
        """The record has a curve of its own (not chargeprice's generic default)."""
        return bool(self.curve) and not self.default_curve


def _num(x: str | None) -> float | None:
    """A CSV cell as a finite float, None when empty or not a number."""
    if x is None or not str(x).strip():
        return None
    try:
        v = float(x)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _need(row: dict, key: str, path: Path, line: int) -> float:
    v = _num(row.get(key))
    if v is None:
        raise ValueError(f"{path}: line {line} has no number in column {key!r}; the file is not the mirror's "
                         "EPA Test Car List (fetch it again: vega data fetch vehicles-epa)")
    return v


def read_epa(path: str | Path) -> list[EpaRow]:
    """The rows of the EPA road-load file (``vehicles/epa_roadload_EV_MY2015-2024.csv``)."""
    path = Path(path)
    out = []
    with open(path, newline="", encoding="utf-8") as f:
        for line, r in enumerate(csv.DictReader(f), start=2):
            out.append(EpaRow(
                line=line, model_year=int(_need(r, "Model Year", path, line)),
                manufacturer=r["Vehicle Manufacturer Name"].strip(), make=r["Represented Test Veh Make"].strip(),
                model=r["Represented Test Veh Model"].strip(), test_vehicle_id=r["Test Vehicle ID"].strip(),
                vehicle_type=r["Vehicle Type"].strip(), drive=r["Drive System Description"].strip(),
                rated_hp=_num(r["Rated Horsepower"]) or 0.0,
                etw_lb=_need(r, "Equivalent Test Weight (lbs.)", path, line),
                a_lbf=_need(r, "Target Coef A (lbf)", path, line), b_lbf_mph=_need(r, "Target Coef B (lbf/mph)", path, line),
                c_lbf_mph2=_need(r, "Target Coef C (lbf/mph**2)", path, line), source_file=r["source_file"].strip()))
    return out


def read_oed(path: str | Path) -> list[OedRow]:
    """The records of the flattened open-ev-data file (``vehicles/open-ev-data_flat.csv``)."""
    out = []
    with open(path, newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            year = _num(r["year"])
            out.append(OedRow(
                src_file=r["src_file"].strip(), make=r["make"].strip(), model=r["model"].strip(),
                year=int(year) if year is not None else None, variant=r["variant"].strip(), trim=r["trim"].strip(),
                drag_cd=_num(r["drag_cd"]), curb_kg=_num(r["curb_kg"]), width_mm=_num(r["width_mm"]),
                height_mm=_num(r["height_mm"]), batt_net_kwh=_num(r["batt_net_kwh"]), dc_max_kw=_num(r["dc_max_kw"]),
                ac_max_kw=_num(r["ac_max_kw"]), wltp_range_km=_num(r.get("wltp_range_km")),
                batt_gross_kwh=_num(r.get("batt_gross_kwh"))))
    return out


def read_cp(path: str | Path) -> list[CpRow]:
    """The records of the chargeprice file (``charging/chargeprice_open-ev-data_ev-data.json``)."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    out = []
    for x in data["data"]:
        dc = x.get("dc_charger") or {}
        curve = tuple((float(c["percentage"]), float(c["power"])) for c in (dc.get("charging_curve") or []))
        year = x.get("release_year")
        out.append(CpRow(
            id=str(x["id"]), brand=str(x["brand"]).strip(), model=str(x["model"]).strip(),
            variant=str(x.get("variant") or "").strip(), release_year=int(year) if year is not None else None,
            kind=str(x.get("type") or ""), usable_kwh=_num(x.get("usable_battery_size")),
            dc_max_kw=_num(dc.get("max_power")), curve=curve,
            default_curve=bool(dc.get("is_default_charging_curve")),
            dc_ports=tuple(str(p) for p in dc.get("ports") or ()),
            ac_ports=tuple(str(p) for p in (x.get("ac_charger") or {}).get("ports") or ())))
    return out


@dataclass(frozen=True)
class Sources:
    """The three inputs, read."""

    epa: list[EpaRow]
    oed: list[OedRow]
    cp: list[CpRow]
    identity: dict
    """``{source key: "key/file:size:sha256"}`` of each input (the library cache key)"""


def load_sources() -> Sources:
    """Fetch (``VEGA_MIRROR`` or origin, size + sha256 checked) and read the three inputs."""
    from vega_core.data.sources import fetch_file, source_identity

    keys = (EPA_SOURCE, OED_SOURCE, CP_SOURCE)
    paths = {k: fetch_file(k, verify_existing=True) for k in keys}
    return Sources(read_epa(paths[EPA_SOURCE]), read_oed(paths[OED_SOURCE]), read_cp(paths[CP_SOURCE]),
                   {k: source_identity(k) for k in keys})
