"""The reviewed joins of the three sources: one :class:`Decision` per library preset, and what is left out.

Every preset is one EPA test configuration (model year, make, model, drive, equivalent test weight) joined to
the record that gives its battery, DC maximum and charging curve. The joins are not fuzzy: each decision names
the records by their exact fields (case and surrounding spaces ignored) and the resolution insists on exactly one
match, so a query that fits several records is refused and reported with the candidates, never guessed:

- :class:`EpaQuery`: year, make, model and, where the model has several configurations, drive / ETW / rated hp.
  All rows of the one matching configuration are used (identical repeats once, differing test vehicles
  averaged: the mean road-load curve);
- :class:`CpQuery`: a chargeprice record (brand, model, variant, year). With a measured curve it gives the battery,
  the DC maximum and the curve, all three from the same record (the curve is kW against the SoC of that battery);
- :class:`OedQuery`: an open-ev-data record (make, model, year, variant, trim, or its ``src_file``). It gives the
  battery and the DC maximum when the chargeprice record is missing or has only chargeprice's generic default
  curve (then the curve is the generic shape of :mod:`vega_core.vehicles.build`), and width, height and Cd for
  the frontal area. ``fallback`` names a second record for fields the first lacks (recorded per field).

Model years: chargeprice is a 2021-09 snapshot, open-ev-data covers 2023-2025, the EPA list 2015-2024. A preset
joined to chargeprice uses the EPA year closest to 2021; one joined to open-ev-data the EPA year of the record (or
the closest, noted). Each decision's ``note`` says why the records are the same car. :data:`LEFT_OUT` lists, with
a reason, the EPA electric models of 2019-2024 that have no decision.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from vega_core.vehicles.sources import CpRow, EpaRow, OedRow, Sources

#: the model years the library covers
MODEL_YEARS = (2019, 2024)


class JoinError(ValueError):
    """A query matches no record, or several (the message lists them)."""


def _norm(s: str | None) -> str:
    """Case-folded, whitespace-collapsed (the only normalisation a join applies)."""
    return " ".join(str(s or "").split()).casefold()


def _exactly_one(what: str, hit: list, label) -> object:
    """The one record of ``hit``; :class:`JoinError` naming ``what`` and listing the candidates (``label(r)``)
    when there are none or several: an ambiguous join is refused, never guessed."""
    if len(hit) != 1:
        cands = "; ".join(label(r) for r in hit)
        raise JoinError(f"{what}: {len(hit)} records" + (f": {cands}" if hit else ""))
    return hit[0]


@dataclass(frozen=True)
class EpaQuery:
    """EPA rows of one test configuration."""

    make: str
    model: str
    year: int
    drive: str | None = None
    etw_lb: float | None = None
    hp: float | None = None

    def describe(self) -> str:
        extra = [f"{k}={v!r}" for k, v in (("drive", self.drive), ("etw_lb", self.etw_lb), ("hp", self.hp)) if v]
        return f"EPA {self.year} {self.make!r} {self.model!r}" + (f" ({', '.join(extra)})" if extra else "")

    def match(self, rows: list[EpaRow]) -> list[EpaRow]:
        """The rows of the one configuration the query names (JoinError when none or several)."""
        hit = [r for r in rows if r.model_year == self.year and _norm(r.make) == _norm(self.make)
               and _norm(r.model) == _norm(self.model)
               and (self.drive is None or _norm(r.drive) == _norm(self.drive))
               and (self.etw_lb is None or r.etw_lb == self.etw_lb)
               and (self.hp is None or r.rated_hp == self.hp)]
        if not hit:
            raise JoinError(f"{self.describe()}: no row")
        configs = sorted({(r.drive, r.etw_lb, r.rated_hp) for r in hit}, key=str)
        if len({(d, w) for d, w, _ in configs}) > 1:
            raise JoinError(f"{self.describe()}: {len(configs)} configurations (drive, ETW lb, hp) "
                            f"{configs}; name one")
        return hit


@dataclass(frozen=True)
class OedQuery:
    """One open-ev-data record."""

    make: str
    model: str
    year: int | None
    variant: str = ""
    trim: str | None = None
    src_file: str | None = None

    def describe(self) -> str:
        t = f" trim {self.trim!r}" if self.trim is not None else ""
        s = f" {self.src_file}" if self.src_file else ""
        return f"open-ev-data {self.make!r} {self.model!r} {self.year} variant {self.variant!r}{t}{s}"

    def match(self, rows: list[OedRow]) -> OedRow:
        hit = [r for r in rows if _norm(r.make) == _norm(self.make) and _norm(r.model) == _norm(self.model)
               and r.year == self.year and _norm(r.variant) == _norm(self.variant)
               and (self.trim is None or _norm(r.trim) == _norm(self.trim))
               and (self.src_file is None or r.src_file == self.src_file)]
        return _exactly_one(self.describe(), hit, lambda r: f"{r.src_file} (trim {r.trim!r}, {r.batt_net_kwh} kWh)")


@dataclass(frozen=True)
class CpQuery:
    """One chargeprice record (``year`` None: any release year)."""

    brand: str
    model: str
    variant: str = ""
    year: int | None = None

    def describe(self) -> str:
        y = f" {self.year}" if self.year is not None else ""
        return f"chargeprice {self.brand!r} {self.model!r} variant {self.variant!r}{y}"

    def match(self, rows: list[CpRow]) -> CpRow:
        hit = [r for r in rows if _norm(r.brand) == _norm(self.brand) and _norm(r.model) == _norm(self.model)
               and _norm(r.variant) == _norm(self.variant) and (self.year is None or r.release_year == self.year)]
        return _exactly_one(self.describe(), hit,
                            lambda r: f"{r.id} ({r.release_year}, {r.usable_kwh} kWh, {r.dc_max_kw} kW)")


@dataclass(frozen=True)
class Decision:
    """One reviewed join: an EPA configuration and the records that complete it."""

    make: str
    model: str
    variant: str
    epa: EpaQuery
    cp: CpQuery | None = None
    oed: OedQuery | None = None
    fallback: OedQuery | None = None
    dims: OedQuery | None = None
    """an open-ev-data record for width / height / Cd when ``oed`` is absent or lacks them"""
    drivetrain: str | None = None
    """FWD / RWD / AWD when the EPA drive column contradicts the model (noted)"""
    default: bool = False
    """the preset a bare model name (``"ioniq 5"``) resolves to"""
    note: str = ""

    @property
    def year(self) -> int:
        return self.epa.year

    @property
    def name(self) -> str:
        return f"{self.make} {self.model} {self.variant} ({self.year})".replace("  ", " ")

    @property
    def key(self) -> str:
        return slug(f"{self.make} {self.model} {self.variant} {self.year}")


def slug(text: str) -> str:
    """``'Model S Plaid 21" (2024)'`` -> ``'model-s-plaid-21in-2024'``."""
    t = re.sub(r"(\d),(\d{3})", r"\1\2", text)  # 4,750 -> 4750
    t = re.sub(r"(\d+)\s*(?:\"|''|-?inch|in\b)", r"\1in", t)
    return re.sub(r"[^a-z0-9]+", "-", t.casefold().replace("+", " plus ")).strip("-")


@dataclass(frozen=True)
class Resolved:
    """A decision with its records."""

    decision: Decision
    epa: list[EpaRow]
    cp: CpRow | None
    oed: OedRow | None
    fallback: OedRow | None
    dims: OedRow | None


def resolve_decision(d: Decision, src: Sources) -> Resolved:
    """The records of ``d`` (JoinError when a query matches no record or several)."""
    return Resolved(d, d.epa.match(src.epa), d.cp.match(src.cp) if d.cp else None,
                    d.oed.match(src.oed) if d.oed else None, d.fallback.match(src.oed) if d.fallback else None,
                    d.dims.match(src.oed) if d.dims else None)


# ============================================================================ the decisions
E, C, O = EpaQuery, CpQuery, OedQuery  # noqa: E741 (compact, reviewable rows)
_W = '"'  # the EPA file's inch mark in most model names
_RWD, _AWD = "2-Wheel Drive, Rear", "All Wheel Drive"
_T3 = O("Tesla", "Model 3", 2024, "", "Rear-Wheel Drive")
_TS = O("Tesla", "Model S", 2025, "")
_TX = O("Tesla", "Model X", 2025, "")
_TY = O("Tesla", "Model Y", 2024, "", "Long Range RWD")
_CP_YEAR = "chargeprice record (2021-09 snapshot), EPA year closest to 2021"


def _d(make, model, variant, epa, **kw) -> Decision:
    return Decision(make, model, variant, epa, **kw)


DECISIONS: tuple[Decision, ...] = (
    # ------------------------------------------------------------------ Tesla
    _d("Tesla", "Model 3", "Standard Range Plus RWD", E("Tesla", "Model 3 Standard Range Plus RWD", 2020),
       cp=C("Tesla", "Model 3", "SR+"), dims=_T3, note=f"SR+ = Standard Range Plus; {_CP_YEAR}"),
    _d("Tesla", "Model 3", "Long Range AWD", E("Tesla", "Model 3 Long Range AWD", 2020),
       cp=C("Tesla", "Model 3", "LR"), dims=_T3, note=f"LR = Long Range (dual motor); {_CP_YEAR}"),
    _d("Tesla", "Model 3", "Performance AWD", E("Tesla", "Model 3 Performance AWD", 2021),
       cp=C("Tesla", "Model 3", "Performance"), dims=_T3, note=_CP_YEAR),
    _d("Tesla", "Model 3", "RWD", E("Tesla", "Model 3 RWD", 2024), oed=_T3, drivetrain="RWD",
       note="EPA drive column says 4-Wheel Drive for the rear-wheel-drive Model 3; the model name is kept"),
    _d("Tesla", "Model 3", "Long Range AWD", E("Tesla", "Model 3 Long Range AWD", 2024),
       oed=O("Tesla", "Model 3", 2024, "Long Range"), default=True, note="2024 (Highland) Long Range"),
    _d("Tesla", "Model Y", "Long Range AWD", E("Tesla", "Model Y Long Range AWD", 2021),
       cp=C("Tesla", "Model Y", "Long Range"), dims=_TY, note=_CP_YEAR),
    _d("Tesla", "Model Y", "Performance AWD", E("Tesla", "Model Y Performance AWD", 2021),
       cp=C("Tesla", "Model Y", "Performance"), dims=_TY, note=_CP_YEAR),
    _d("Tesla", "Model Y", "Long Range AWD", E("Tesla", "Model Y Long Range AWD", 2024),
       oed=O("Tesla", "Model Y", 2024, "Long Range AWD"), default=True),
    _d("Tesla", "Model Y", "Performance AWD", E("Tesla", "Model Y Performance AWD", 2024),
       oed=O("Tesla", "Model Y", 2024, "Performance")),
    _d("Tesla", "Model S", "Long Range", E("Tesla", "Model S Long Range", 2020),
       cp=C("Tesla", "Model S", "Long Range (Raven)"), dims=_TS, note=f"2019-2020 'Raven' Long Range; {_CP_YEAR}"),
    _d("Tesla", "Model S", "Standard Range", E("Tesla", "Model S Standard Range", 2020),
       cp=C("Tesla", "Model S", "Standard Range"), dims=_TS, note=_CP_YEAR),
    _d("Tesla", "Model S", 'Performance 19"', E("Tesla", f"Model S Performance (19{_W} Wheel)", 2020),
       cp=C("Tesla", "Model S", "Performance"), dims=_TS, note=_CP_YEAR),
    _d("Tesla", "Model S", 'Performance 21"', E("Tesla", f"Model S Performance (21{_W} Wheels)", 2020),
       cp=C("Tesla", "Model S", "Performance"), dims=_TS, note=_CP_YEAR),
    _d("Tesla", "Model S", "Long Range", E("Tesla", "Model S Long Range", 2024), oed=_TS, default=True,
       note="open-ev-data has the Model S only as 2025 (same 95 kWh, 250 kW)"),
    _d("Tesla", "Model S", 'Plaid 19"', E("Tesla", f"Model S Plaid (19{_W} Wheels)", 2024),
       oed=O("Tesla", "Model S", 2025, "Plaid"), note="open-ev-data 2025 record"),
    _d("Tesla", "Model S", 'Plaid 21"', E("Tesla", f"Model S Plaid (21{_W} Wheels)", 2024),
       oed=O("Tesla", "Model S", 2025, "Plaid"), note="open-ev-data 2025 record"),
    _d("Tesla", "Model X", "Long Range", E("Tesla", "Model X Long Range", 2020),
       cp=C("Tesla", "Model X", "long range", 2020), dims=_TX, note=_CP_YEAR),
    _d("Tesla", "Model X", "Standard Range", E("Tesla", "Model X Standard Range", 2020),
       cp=C("Tesla", "Model X", "Standard Range", 2020), dims=_TX, note=_CP_YEAR),
    _d("Tesla", "Model X", 'Performance 20"', E("Tesla", f"Model X Performance (20{_W} Wheels)", 2020),
       cp=C("Tesla", "Model X", "Performance", 2020), dims=_TX, note=_CP_YEAR),
    _d("Tesla", "Model X", 'Performance 22"', E("Tesla", f"Model X Performance (22{_W} Wheels)", 2020),
       cp=C("Tesla", "Model X", "Performance", 2020), dims=_TX, note=_CP_YEAR),
    _d("Tesla", "Model X", "Long Range", E("Tesla", "Model X Long Range", 2024), oed=_TX, default=True,
       note="open-ev-data has the Model X only as 2025"),
    _d("Tesla", "Model X", 'Plaid 20"', E("Tesla", f"Model X Plaid (20{_W} Wheels)", 2024),
       oed=O("Tesla", "Model X", 2025, "Plaid"), note="open-ev-data 2025 record"),
    _d("Tesla", "Model X", 'Plaid 22"', E("Tesla", f"Model X Plaid (22{_W} Wheels)", 2024),
       oed=O("Tesla", "Model X", 2025, "Plaid"), note="open-ev-data 2025 record"),
    # ------------------------------------------------------------------ Hyundai, Genesis, Kia
    _d("Hyundai", "Ioniq 5", "Long Range RWD", E("Hyundai", "Ioniq 5", 2022, drive=_RWD, hp=225),
       cp=C("Hyundai", "Ioniq 5", ""), dims=O("Hyundai", "IONIQ 5", 2023, "", "Base"), default=True,
       note="the 225 hp RWD is the Long Range (the 167 hp one the 58 kWh Standard Range, left out); " + _CP_YEAR),
    _d("Hyundai", "Ioniq 5", "Long Range AWD (ETW 4,750 lb)", E("Hyundai", "Ioniq 5", 2022, drive=_AWD, etw_lb=4750),
       cp=C("Hyundai", "Ioniq 5", ""), dims=O("Hyundai", "IONIQ 5", 2023, "AWD"),
       note="two AWD test configurations with no trim name (ETW 4,750 and 5,000 lb): both kept, named by ETW"),
    _d("Hyundai", "Ioniq 5", "Long Range AWD (ETW 5,000 lb)", E("Hyundai", "Ioniq 5", 2022, drive=_AWD, etw_lb=5000),
       cp=C("Hyundai", "Ioniq 5", ""), dims=O("Hyundai", "IONIQ 5", 2023, "AWD"),
       note="see the ETW 4,750 lb configuration"),
    _d("Hyundai", "Ioniq 6", 'Long Range RWD 18"', E("Hyundai", "Ioniq 6 Long range RWD (18'' Wheels)", 2024),
       oed=O("Hyundai", "IONIQ 6", 2024, "Long Range"), default=True),
    _d("Hyundai", "Ioniq 6", 'Long Range RWD 20"', E("Hyundai", "Ioniq 6 Long range RWD (20'' Wheels)", 2024),
       oed=O("Hyundai", "IONIQ 6", 2024, "Long Range")),
    _d("Hyundai", "Ioniq 6", 'Long Range AWD 18"', E("Hyundai", "Ioniq 6 Long range AWD (18'' Wheels)", 2024),
       oed=O("Hyundai", "IONIQ 6", 2024, "AWD")),
    _d("Hyundai", "Ioniq 6", 'Long Range AWD 20"', E("Hyundai", "Ioniq 6 Long range AWD (20'' Wheels)", 2024),
       oed=O("Hyundai", "IONIQ 6", 2024, "AWD")),
    _d("Hyundai", "Ioniq 6", "Standard Range RWD", E("Hyundai", "Ioniq 6 Standard Range RWD", 2024),
       oed=O("Hyundai", "IONIQ 6", 2024, "", "Standard Range")),
    _d("Hyundai", "Kona Electric", "64 kWh", E("HYUNDAI", "Kona Electric", 2021),
       cp=C("Hyundai", "Kona", "64 kWh 11 kW-AC", 2020),
       dims=O("Hyundai", "Kona Electric", 2023, "Long Range"), default=True,
       note="first-generation Kona Electric, US: 64 kWh only; " + _CP_YEAR),
    _d("Hyundai", "Kona Electric", "Long Range", E("Hyundai", "Kona Electric Long range", 2024),
       oed=O("Hyundai", "Kona Electric", 2024, "Long Range"), note="second generation"),
    _d("Hyundai", "Kona Electric", "Standard Range", E("Hyundai", "Kona Electric Standard range", 2024),
       oed=O("Hyundai", "Kona Electric", 2024, "", "Standard Range"), note="second generation"),
    _d("Hyundai", "Ioniq Electric", "38 kWh", E("Hyundai", "Ioniq Electric", 2020),
       cp=C("Hyundai", "Ioniq", "", 2019), default=True,
       note="the 2019 refresh with the 38.3 kWh battery (model years 2020-2021 in the US); " + _CP_YEAR),
    _d("Hyundai", "Ioniq Electric", "28 kWh", E("HYUNDAI", "IONIQ", 2019), cp=C("Hyundai", "Ioniq", "", 2016),
       note="the first Ioniq Electric (28 kWh) was sold until model year 2019"),
    _d("Genesis", "GV60", "Standard RWD", E("Genesis", "GV60 Standard", 2024),
       oed=O("Genesis", "GV60", 2024, "", "Base"), default=True),
    _d("Genesis", "GV60", 'Advanced AWD 19"', E("Genesis", "GV60 Advanced (19'' Wheels)", 2024),
       oed=O("Genesis", "GV60", 2024, "Advanced"), fallback=O("Genesis", "GV60", 2024, "", "Base"),
       note="the Advanced record gives no DC maximum: the base record's (same 800 V E-GMP battery)"),
    _d("Genesis", "GV60", "Performance AWD", E("Genesis", "GV60 Performance", 2024),
       oed=O("Genesis", "GV60", 2024, "Performance"), fallback=O("Genesis", "GV60", 2024, "", "Base"),
       note="the Performance record gives no DC maximum: the base record's (same battery)"),
    _d("Genesis", "Electrified G80", "AWD", E("Genesis", "Electrified G80", 2024),
       oed=O("Genesis", "Electrified G80", 2024, "")),
    _d("Genesis", "Electrified GV70", "AWD", E("Genesis", "Electrified GV70", 2024),
       oed=O("Genesis", "GV70 Electrified", 2024, "")),
    _d("Kia", "EV6", "Long Range RWD", E("KIA", "EV6 Long Range RWD", 2022), cp=C("Kia", "EV6", "Long Range 2WD"),
       default=True, note="chargeprice gives only its default curve for the EV6: the generic shape is used"),
    _d("Kia", "EV6", "Standard Range RWD", E("KIA", "EV6 Standard Range RWD", 2022),
       cp=C("Kia", "EV6", "Standard Range 2WD")),
    _d("Kia", "EV6", 'Long Range AWD 19"', E("KIA", "EV6 Long Range AWD (19inch tire)", 2022),
       cp=C("Kia", "EV6", "Long Range 2WD"),
       note="chargeprice has the Long Range as 2WD only; the AWD has the same 77.4 kWh battery"),
    _d("Kia", "EV6", "GT AWD", E("KIA", "EV6 AWD GT", 2023), cp=C("Kia", "EV6", "Long Range 2WD"),
       note="the GT has the Long Range's 77.4 kWh battery (chargeprice record of the Long Range 2WD)"),
    _d("Kia", "Niro EV", "64 kWh", E("Kia", "Niro Electric", 2021), cp=C("Kia", "e-Niro", "64 kWh", 2020),
       default=True, note="e-Niro is the European name of the Niro EV; " + _CP_YEAR),
    _d("Kia", "Soul EV", "64 kWh", E("Kia", "Soul Electric", 2021), cp=C("Kia", "e-Soul", "64 kWh", 2019),
       default=True, note="e-Soul is the European name; US 2020-2021 Soul EV has the 64 kWh battery; " + _CP_YEAR),
    # ------------------------------------------------------------------ Ford, GM, Honda
    _d("Ford", "Mustang Mach-E", "Standard Range RWD", E("Ford", "Mach-E RWD", 2022),
       cp=C("Ford", "Mustang Mach e", "RWD 75,7 kWh"),
       dims=O("Ford", "Mustang Mach-E", 2023, "Select"), default=True,
       note="266 hp RWD = Standard Range (75.7 kWh gross, 70 usable); " + _CP_YEAR),
    _d("Ford", "Mustang Mach-E", "Standard Range AWD", E("Ford", "Mustang Mach-E AWD", 2022),
       cp=C("Ford", "Mustang Mach e", "AWD 75,7 kWh"), dims=O("Ford", "Mustang Mach-E", 2023, "Select"),
       note="266 hp AWD = Standard Range; " + _CP_YEAR),
    _d("Ford", "Mustang Mach-E", "Extended Range AWD", E("Ford", "Mach-E Extended Range AWD", 2022),
       cp=C("Ford", "Mustang Mach e", "AWD 98,8 kWh"), dims=O("Ford", "Mustang Mach-E", 2023, "Extended Range"),
       note=_CP_YEAR),
    _d("Ford", "Mustang Mach-E", "GT", E("Ford", "Mach-E GT Base", 2022), cp=C("Ford", "Mustang Mach e", "GT"),
       dims=O("Ford", "Mustang Mach-E", 2023, "GT"), note=_CP_YEAR),
    _d("Ford", "Mustang Mach-E", "GT Performance Edition", E("Ford", "Mach-E GT Performance Edition", 2022),
       cp=C("Ford", "Mustang Mach e", "GT"), dims=O("Ford", "Mustang Mach-E", 2023, "GT"),
       note="same battery as the GT; " + _CP_YEAR),
    _d("Ford", "F-150 Lightning", "Platinum (Extended Range)", E("Ford", "F-150 Lightning Platinum", 2024),
       oed=O("Ford", "F-150 Lightning", 2024, "Platinum"), default=True,
       note="the unnamed 'F-150 Lightning' rows (two configurations, no trim) are left out"),
    _d("Chevrolet", "Bolt EV", "60 kWh", E("CHEVROLET", "BOLT", 2019), cp=C("Chevrolet", "Bolt", "60 kWh"),
       note="model years 2017-2019 have the 60 kWh battery of the chargeprice record"),
    _d("Chevrolet", "Bolt EV", "65 kWh", E("CHEVROLET", "BOLT EV", 2023), oed=O("Chevrolet", "Bolt EV", 2023, ""),
       default=True),
    _d("Chevrolet", "Bolt EUV", "", E("CHEVROLET", "BOLT EUV", 2023), oed=O("Chevrolet", "Bolt EUV", 2023, ""),
       default=True),
    _d("Chevrolet", "Equinox EV", "FWD", E("CHEVROLET", "EQUINOX EV FWD", 2024),
       oed=O("Chevrolet", "Equinox EV", 2024, ""), drivetrain="FWD", default=True,
       note="EPA drive column says All Wheel Drive for the FWD model; the model name is kept"),
    _d("Chevrolet", "Equinox EV", "AWD", E("CHEVROLET", "EQUINOX EV AWD", 2024),
       oed=O("Chevrolet", "Equinox EV", 2024, ""),
       note="open-ev-data gives the battery only in the base (LT) record; FWD and AWD share the pack"),
    _d("Chevrolet", "Blazer EV", "LT AWD", E("CHEVROLET", "BLAZER EV AWD", 2024, etw_lb=5500),
       oed=O("Chevrolet", "Blazer EV", 2024, ""), default=True,
       note="the 295 hp 5,500 lb AWD (two test vehicles averaged) is the LT of the base record; the 500 hp SS "
            "and the RWD are left out (no battery record of their own)"),
    _d("Cadillac", "Lyriq", "RWD", E("CADILLAC", "LYRIQ EV", 2023, drive=_RWD),
       oed=O("Cadillac", "Lyriq", 2023, "", "Rear-Wheel Drive"), default=True),
    _d("Cadillac", "Lyriq", "AWD", E("CADILLAC", "LYRIQ AWD", 2024), oed=O("Cadillac", "Lyriq", 2024, "All-Wheel Drive"),
       fallback=O("Cadillac", "Lyriq", 2024, "", "Rear-Wheel Drive"),
       note="the AWD record is empty: battery, DC maximum and size of the RWD record (same pack)"),
    _d("Honda", "Prologue", "FWD", E("HONDA", "PROLOGUE FWD", 2024), oed=O("Honda", "Prologue", 2024, ""),
       drivetrain="FWD", default=True, note="EPA drive column says All Wheel Drive for the FWD model"),
    _d("Honda", "Prologue", "AWD", E("HONDA", "PROLOGUE AWD", 2024),
       oed=O("Honda", "Prologue", 2024, "All-Wheel Drive")),
    # ------------------------------------------------------------------ VW group
    _d("Volkswagen", "ID.4", "Pro RWD", E("Volkswagen", "ID.4 Pro", 2022), cp=C("Volkswagen", "ID.4", "77 kWh"),
       dims=O("Volkswagen", "ID.4", 2023, ""), note="Pro = 77 kWh; " + _CP_YEAR),
    _d("Volkswagen", "ID.4", "AWD Pro", E("Volkswagen", "ID.4 AWD Pro", 2022), cp=C("Volkswagen", "ID.4", "77 kWh"),
       dims=O("Volkswagen", "ID.4", 2023, ""), note="the AWD Pro has the Pro's 77 kWh battery; " + _CP_YEAR),
    _d("Volkswagen", "ID.4", "Pro RWD", E("Volkswagen", "ID.4 Pro", 2024), oed=O("Volkswagen", "ID.4", 2024, ""),
       default=True),
    _d("Audi", "e-tron", "55 quattro", E("AUDI", "e-tron 55 quattro", 2019), cp=C("Audi", "e-tron 55", ""),
       default=True, note=_CP_YEAR),
    _d("Audi", "e-tron Sportback", "55 quattro", E("AUDI", "Audi e-tron 55 quattro Sportback", 2021),
       cp=C("Audi", "e-tron 55", ""), default=True,
       note="same battery as the e-tron 55; two rows of one configuration (different C) averaged"),
    _d("Audi", "Q4 e-tron", "40", E("Audi", "Q4 e-tron 40", 2022), cp=C("Audi", "Q4 e-tron", ""),
       dims=O("Audi", "Q4 e-tron", 2023, "", "40"), default=True,
       note="the chargeprice record without a variant is the 77 kWh, 125 kW single-motor Q4 (the 40)"),
    _d("Audi", "Q4 e-tron", "50 quattro", E("Audi", "Q4 e-tron 50", 2022), cp=C("Audi", "Q4 e-tron", "50 quattro"),
       dims=O("Audi", "Q4 e-tron", 2023, "", "50"), note=_CP_YEAR),
    _d("Audi", "Q4 Sportback e-tron", "50 quattro", E("Audi", "Q4 e-tron 50 Sportback", 2023),
       cp=C("Audi", "Q4 Sportback e-tron", "50 quattro"), dims=O("Audi", "Q4 e-tron", 2023, "Sportback", "50"),
       default=True, note="the 2023 row: the Sportback has no 2022 EPA row"),
    _d("Audi", "Q8 e-tron", "55 quattro", E("AUDI", "Q8 e-tron quattro", 2024),
       oed=O("Audi", "Q8 e-tron", 2024, "", "55"), default=True),
    _d("Audi", "Q8 Sportback e-tron", "55 quattro", E("AUDI", "Q8 Sportback e-tron quattro", 2024),
       oed=O("Audi", "Q8 e-tron", 2024, "Sportback", "55"), default=True),
    _d("Audi", "e-tron GT", "quattro", E("Audi", "e-tron GT", 2024), oed=O("Audi", "e-tron GT", 2024, ""),
       default=True),
    _d("Audi", "RS e-tron GT", "", E("Audi", "RS e-tron GT", 2024), oed=O("Audi", "e-tron GT", 2024, "RS"),
       default=True),
    _d("Porsche", "Taycan", "RWD (Performance Battery)", E("Porsche", "Taycan Performance Battery", 2024),
       oed=O("Porsche", "Taycan", 2024, ""), default=True, note="the base Taycan is the Performance Battery RWD"),
    _d("Porsche", "Taycan", "4S (Performance Battery Plus)", E("Porsche", "Taycan 4S Perf Battery Plus", 2024),
       oed=O("Porsche", "Taycan", 2024, "4S"), fallback=O("Porsche", "Taycan", 2024, ""),
       note="the 4S record's 83.7 kWh is the Performance Battery Plus; its AC maximum from the base record"),
    _d("Porsche", "Taycan", "Turbo", E("Porsche", "Taycan Turbo", 2024), oed=O("Porsche", "Taycan", 2024, "Turbo"),
       fallback=O("Porsche", "Taycan", 2024, "")),
    _d("Porsche", "Taycan", "Turbo S", E("Porsche", "Taycan Turbo S", 2020), cp=C("Porsche", "Taycan", "Turbo S"),
       dims=O("Porsche", "Taycan", 2024, ""), note="EPA has the Turbo S only as 2020; chargeprice default curve"),
    _d("Porsche", "Taycan Cross Turismo", "4", E("Porsche", "Taycan 4 Cross Turismo", 2024),
       oed=O("Porsche", "Taycan", 2024, "4S"), fallback=O("Porsche", "Taycan", 2024, ""), default=True,
       note="the Cross Turismo comes only with the Performance Battery Plus: the 83.7 kWh of the Taycan 4S record"),
    _d("Volkswagen", "e-Golf", "", E("VOLKSWAGEN", "e-Golf", 2019), cp=C("Volkswagen", "e-Golf", "", 2020),
       drivetrain="FWD", default=True,
       note="the 2017-2020 e-Golf (35.8 kWh gross); EPA drive column says All Wheel Drive for the FWD car; "
            + _CP_YEAR),
    # ------------------------------------------------------------------ BMW, Mini, Rolls-Royce
    _d("BMW", "i4", 'eDrive35 18"', E("BMW", "i4 eDrive 35 Gran Coupe (18'' Wheels)", 2024),
       oed=O("BMW", "i4", 2024, "eDrive35")),
    _d("BMW", "i4", 'eDrive35 19"', E("BMW", "i4 eDrive 35 Gran Coupe (19'' Wheels)", 2024),
       oed=O("BMW", "i4", 2024, "eDrive35"), note="two rows of one configuration averaged"),
    _d("BMW", "i4", 'eDrive40 18"', E("BMW", f"i4 eDrive 40 Gran Coupe (18{_W} Wheels)", 2024),
       oed=O("BMW", "i4", 2024, "eDrive40")),
    _d("BMW", "i4", 'eDrive40 19"', E("BMW", f"i4 eDrive 40 Gran Coupe (19{_W} Wheels)", 2024),
       oed=O("BMW", "i4", 2024, "eDrive40"), default=True, note="two rows of one configuration averaged"),
    _d("BMW", "i4", 'xDrive40 18"', E("BMW", f"i4 xDrive40 Gran Coupe (18{_W} Wheels)", 2024),
       oed=O("BMW", "i4", 2024, "xDrive40")),
    _d("BMW", "i4", 'xDrive40 19"', E("BMW", f"i4 xDrive40 Gran Coupe (19{_W} Wheels)", 2024),
       oed=O("BMW", "i4", 2024, "xDrive40"), note="two rows of one configuration averaged"),
    _d("BMW", "i4", 'M50 19"', E("BMW", f"i4 M50 Gran Coupe (19{_W} Wheels)", 2024), oed=O("BMW", "i4", 2024, "M50"),
       note="two rows of one configuration averaged"),
    _d("BMW", "i4", 'M50 20"', E("BMW", f"i4 M50 Gran Coupe (20{_W} Wheels)", 2024), oed=O("BMW", "i4", 2024, "M50")),
    _d("BMW", "i5", 'eDrive40 19"', E("BMW", "i5 eDrive40 Sedan (19'' Wheels)", 2024), oed=O("BMW", "i5", 2024, ""),
       default=True),
    _d("BMW", "i5", 'eDrive40 20"', E("BMW", "i5 eDrive40 Sedan (20'' Wheels)", 2024), oed=O("BMW", "i5", 2024, "")),
    _d("BMW", "i5", 'M60 xDrive 19"', E("BMW", f"i5 M60 xDrive Sedan (19{_W} Wheels)", 2024),
       oed=O("BMW", "i5", 2024, "M60")),
    _d("BMW", "i5", 'M60 xDrive 20"', E("BMW", f"i5 M60 xDrive Sedan (20{_W} Wheels)", 2024),
       oed=O("BMW", "i5", 2024, "M60")),
    _d("BMW", "i7", 'xDrive60 19"', E("BMW", f"i7 xDrive60 Sedan (19{_W} Wheels)", 2024),
       oed=O("BMW", "i7", 2024, ""), default=True),
    _d("BMW", "i7", 'xDrive60 20"', E("BMW", f"i7 xDrive60 Sedan (20{_W} Wheels)", 2024), oed=O("BMW", "i7", 2024, "")),
    _d("BMW", "i7", 'M70 xDrive 20"', E("BMW", f"i7 M70 xDrive Sedan (20{_W} Wheels)", 2024),
       oed=O("BMW", "i7", 2024, "M70")),
    _d("BMW", "iX", 'xDrive40 20"', E("BMW", f"iX xDrive40 (20{_W} Wheels)", 2024),
       oed=O("BMW", "iX", 2024, "xDrive40")),
    _d("BMW", "iX", 'xDrive50 20"', E("BMW", f"iX xDrive50 (20{_W} Wheels)", 2024),
       oed=O("BMW", "iX", 2024, "xDrive50"), default=True),
    _d("BMW", "iX", 'xDrive50 21"', E("BMW", f"iX xDrive50 (21{_W} Wheels)", 2024),
       oed=O("BMW", "iX", 2024, "xDrive50")),
    _d("BMW", "iX", 'M60 21"', E("BMW", f"iX M60 (21{_W} Wheels)", 2024), oed=O("BMW", "iX", 2024, "M60")),
    _d("BMW", "i3s", "120 Ah", E("BMW", "I3s", 2020), cp=C("BMW", "i3S", "120 Ah", 2019), default=True,
       note="2019-2021 US i3s have the 120 Ah (42.2 kWh gross) battery; " + _CP_YEAR),
    _d("Mini", "Cooper SE", "Hardtop 2 Door", E("BMW", "MINI COOPER SE HARDTOP 2 DOOR", 2023),
       oed=O("Mini", "Cooper SE", 2023, ""), default=True,
       note="the 2023 (F56) record; the 2024 open-ev-data record is the next generation"),
    _d("Rolls-Royce", "Spectre", '22"', E("Rolls Royce", f"Spectre (22{_W} Wheels)", 2024),
       oed=O("Rolls-Royce", "Spectre", 2024, ""), default=True),
    # ------------------------------------------------------------------ Mercedes-Benz
    _d("Mercedes-Benz", "EQB", "250+", E("Mercedes-Benz", "EQB 250+", 2024), oed=O("Mercedes-Benz", "EQB", 2024, ""),
       default=True, note="the record without a variant (the base EQB) is joined to the EPA's base, front-drive EQB, the 250+"),
    _d("Mercedes-Benz", "EQE", "350+", E("Mercedes-Benz", "EQE 350+", 2024), oed=O("Mercedes-Benz", "EQE", 2024, ""),
       drivetrain="RWD", default=True,
       note="the base EQE record is the rear-drive 350+ (EPA drive column says All Wheel Drive)"),
    _d("Mercedes-Benz", "EQE SUV", "350+", E("Mercedes-Benz", "EQE 350+ (SUV)", 2024),
       oed=O("Mercedes-Benz", "EQE SUV", 2024, ""), default=True, note="the base EQE SUV record is the 350+"),
    _d("Mercedes-Benz", "EQS", "450+", E("Mercedes-Benz", "EQS 450+", 2024), oed=O("Mercedes-Benz", "EQS", 2024, ""),
       drivetrain="RWD", default=True,
       note="the base EQS record is the rear-drive 450+ (EPA drive column says All Wheel Drive)"),
    _d("Mercedes-Benz", "EQS SUV", "450+", E("Mercedes-Benz", "EQS 450+ (SUV)", 2024),
       oed=O("Mercedes-Benz", "EQS SUV", 2024, ""), drivetrain="RWD", default=True,
       note="the base EQS SUV record is the rear-drive 450+ (EPA drive column says All Wheel Drive)"),
    # ------------------------------------------------------------------ others
    _d("Nissan", "Leaf", "40 kWh", E("NISSAN", "LEAF", 2022, hp=147), cp=C("Nissan", "Leaf", "40 kWh"),
       dims=O("Nissan", "LEAF", 2023, ""), default=True, note="147 hp = the 40 kWh Leaf; " + _CP_YEAR),
    _d("Nissan", "Leaf", "SV/SL Plus 62 kWh", E("NISSAN", "LEAF SV/SL", 2022), cp=C("Nissan", "Leaf", "e+ 62 kWh"),
       dims=O("Nissan", "LEAF", 2023, ""),
       note="the 214 hp Leaf is the 62 kWh Plus (e+ in Europe); chargeprice default curve"),
    _d("Nissan", "Ariya", "Engage FWD", E("NISSAN", "ARIYA ENGAGE", 2024), oed=O("Nissan", "Ariya", 2024, ""),
       default=True, note="the Engage is the 63 kWh Ariya"),
    _d("Nissan", "Ariya", "Engage e-4ORCE", E("NISSAN", "ARIYA ENGAGE e-4ORCE", 2024),
       oed=O("Nissan", "Ariya", 2024, ""), note="the Engage e-4ORCE has the Engage's 63 kWh battery"),
    _d("Rivian", "R1T", "Large pack", E("Rivian", "R1T", 2022), oed=O("Rivian", "R1T", 2023, ""), default=True,
       note="the 2022 R1T came only with the Large pack of the 2023 Adventure record; two test rows averaged"),
    _d("Rivian", "R1S", "Large pack", E("Rivian", "R1S", 2022), oed=O("Rivian", "R1S", 2023, ""), default=True,
       note="the 2022 R1S came only with the Large pack of the 2023 Adventure record; two test rows averaged"),
    _d("Lucid", "Air", "Grand Touring", E("2022", "Lucid Air Grand Touring", 2022),
       oed=O("Lucid", "Air", None, "Grand Touring", src_file="src/lucid/air/2023/air_grand_touring.json"),
       fallback=O("Lucid", "Air", 2023, ""),
       note="the EPA file has the model year in the make column for Lucid; the GT record gives no DC maximum: "
            "the 2023 base record's (same 900 V platform)"),
    _d("Lucid", "Air", "Touring", E("2023", "Lucid Air Touring", 2023),
       oed=O("Lucid", "Air", None, "Touring", src_file="src/lucid/air/2023/air_touring.json"),
       fallback=O("Lucid", "Air", 2023, ""), note="the Touring record gives no DC maximum: the base record's"),
    _d("Lucid", "Air", 'Pure RWD 19"', E("2024", 'Air Pure RWD w/19" wheels', 2024), oed=O("Lucid", "Air", 2024, ""),
       default=True),
    _d("Lucid", "Air", 'Pure RWD 20"', E("2024", 'Air Pure RWD w/20" wheels', 2024), oed=O("Lucid", "Air", 2024, "")),
    _d("Lucid", "Air", "Sapphire", E("2024", "Air Sapphire AWD", 2024),
       oed=O("Lucid", "Air", None, "Sapphire", src_file="src/lucid/air/2024/air_sapphire.json"),
       fallback=O("Lucid", "Air", 2024, ""), note="the Sapphire record gives no DC maximum: the base record's"),
    _d("Polestar", "Polestar 2", "Long Range Dual Motor", E("Polestar", "Polestar 2", 2021),
       cp=C("Polestar", "2", ""), dims=O("Polestar", "Polestar 2", 2023, ""), default=True,
       note="the 2021 Polestar 2 was the Launch Edition dual motor; " + _CP_YEAR),
    _d("Polestar", "Polestar 2", "Long Range Dual Motor", E("Polestar", "Polestar 2 Dual Motor", 2024),
       oed=O("Polestar", "Polestar 2", 2024, "")),
    _d("Jaguar", "I-Pace", "EV400", E("Jaguar", "I-PACE", 2021), cp=C("Jaguar", "i-Pace", "EV400"), default=True,
       note="three test rows of one configuration averaged; " + _CP_YEAR),
    _d("Mazda", "MX-30", "", E("MAZDA", "MX-30", 2022), cp=C("Mazda", "MX-30", ""), default=True, note=_CP_YEAR),
    _d("Volvo", "XC40 Recharge", "Twin (P8)", E("Volvo", "XC40 P8 AWD", 2021), cp=C("Volvo", "XC40", "P8 Recharge"),
       dims=O("Volvo", "EX40", 2023, "Twin Motor"), default=True,
       note="P8 = the twin-motor XC40 Recharge; " + _CP_YEAR),
    _d("Volvo", "XC40 Recharge", "Single Motor", E("Volvo", "XC40 Recharge", 2024), oed=O("Volvo", "EX40", 2024, ""),
       drivetrain="RWD", note="EX40 is the XC40 Recharge's new name; EPA drive column says All Wheel Drive for "
                             "the 2024 single-motor (rear-drive) model"),
    _d("Volvo", "C40 Recharge", "Twin", E("Volvo", "C40 Recharge twin", 2023),
       oed=O("Volvo", "EC40", 2023, "Twin Motor"), default=True, note="EC40 is the C40 Recharge's new name"),
    _d("Volvo", "C40 Recharge", "Single Motor", E("Volvo", "C40 Recharge", 2024), oed=O("Volvo", "EC40", 2024, ""),
       drivetrain="RWD", note="EC40 is the C40 Recharge's new name; EPA drive column says All Wheel Drive for "
                             "the single-motor (rear-drive) model"),
    _d("Toyota", "bZ4X", "FWD", E("TOYOTA", "bZ4X", 2023), oed=O("Toyota", "bZ4X", 2023, ""), default=True),
    _d("Lexus", "RZ", "450e AWD", E("LEXUS", "RZ 450e AWD", 2024), oed=O("Lexus", "RZ 450e", 2024, ""), default=True,
       note="two rows of one configuration averaged"),
    _d("Fiat", "500e", "", E("Fiat", "500e", 2024), oed=O("Fiat", "500e", 2024, ""), default=True),
    _d("VinFast", "VF 8", "Eco", E("VinFast", "VF 8 Eco", 2023), oed=O("VinFast", "VF 8", 2023, ""), default=True),
    _d("VinFast", "VF 9", "Eco", E("VinFast", "VF 9 Eco", 2024), oed=O("VinFast", "VF 9", 2024, ""), default=True),
    _d("Maserati", "GranTurismo Folgore", "", E("Maserati", "Granturismo Folgore", 2024),
       oed=O("Maserati", "GranTurismo Folgore", 2023, ""), default=True, note="open-ev-data 2023 record"),
    _d("Maserati", "GranCabrio Folgore", "", E("Maserati", "Grancabrio Folgore", 2024),
       oed=O("Maserati", "GranCabrio Folgore", 2025, ""), default=True, note="open-ev-data 2025 record"),
    _d("Rimac", "Nevera", "", E("Bugatti Rimac", "Nevera", 2024), oed=O("Rimac", "Nevera", 2024, ""), default=True),
    _d("Faraday Future", "FF 91", "", E("Faraday", "FF 91", 2023), oed=O("Faraday Future", "FF 91", 2023, ""),
       default=True),
    # ------------------------------------------------------------------ issue 27: the TUM drives' BMW i3
    _d("BMW", "i3", "60 Ah", E("BMW", "I3 BEV", 2015), cp=C("BMW", "i3", "60 Ah"), default=True,
       note="the first BMW i3 (60 Ah cells, model years 2014-2016: 21.6 kWh gross = 96 cells x 60 Ah x 3.75 V, "
            "18.8 kWh usable), the car of the TUM drive logs (driving/bmw_i3); EPA MY 2015 row (the MY 2016 row "
            "is the same test vehicle and curve); battery, DC maximum (47 kW measured peak on a 50 kW CCS "
            "charger) and curve of the chargeprice 60 Ah record; no open-ev-data record (area: the Car median)"),
)


# ============================================================================ what is left out, and why
#: EPA models (make, model regex) that are not battery-electric: plug-in hybrids and range extenders
NOT_BEV: tuple[tuple[str, str], ...] = (
    ("BMW", r"^(530e|740e|745e|x3 xdrive30e|i8 roadster|i3s rex)"), ("MINI", r"countryman all4"),
    ("CHEVROLET", r"^volt$"), ("HONDA", r"plug-in hybrid"), ("TOYOTA", r"prius prime"),
    ("MITSUBISHI", r"outlander phev"), ("HYUNDAI", r"(phev|plug-in hybrid)"), ("KIA", r"(plug-in)"),
    ("Land Rover", r"range rover sport"), ("Volvo", r"\bt8\b"), ("Karma", r"revero"),
)
#: EPA models that are not passenger vehicles sold to the public
NOT_PASSENGER: tuple[tuple[str, str], ...] = (
    ("CRUISE", r".*"), ("Canoo", r".*"), ("Mullen", r".*"), ("Hyundai", r"robotaxi"), ("Jaguar", r"autonomous"),
)
#: reasons for EPA electric models with no decision (make, model regex, reason); the rest: "no reviewed join"
LEFT_OUT_REASONS: tuple[tuple[str, str, str], ...] = (
    ("Hyundai", r"^ioniq 5$", "the 167 hp Standard Range (58 kWh) has no battery record in either source"),
    ("KIA", r"^ev9", "no battery or charging record in open-ev-data or chargeprice"),
    ("KIA", r"^niro electric$", "the second-generation Niro EV (2023-2024) has no battery record"),
    ("KIA", r"^ev6$", "an unnamed EV6 AWD configuration (the named ones are in the library)"),
    ("AUDI", r"^e-tron s$", "four road-load curves under one name and ETW (SUV / Sportback, wheels): ambiguous"),
    ("AUDI", r"^sq8", "no SQ8 battery record in open-ev-data"),
    ("Ford", r"^f-150 lightning$", "two configurations (6,500 / 7,000 lb) without a trim name: ambiguous battery"),
    ("Ford", r"^mach-e$", "rows named only 'Mach-E' (battery not named); the named Mach-E trims are in the library"),
    ("CHEVROLET", r"^silverado ev$", "two configurations (8,500 / 9,000 lb) without a trim name: ambiguous"),
    ("Rivian", r".", "2023-2024 Rivians name Dual Standard / Large / Max packs that open-ev-data does not give "
                     "(one Adventure record); the 2022 R1T and R1S are in the library"),
    ("NISSAN", r"^ariya (venture|evolve|platinum)", "the 87 kWh Ariya has no battery record"),
    ("Subaru", r"solterra", "no battery record in open-ev-data or chargeprice"),
    ("ACURA", r"zdx", "no battery record in open-ev-data or chargeprice"),
    ("GMC", r"hummer", "no battery record in open-ev-data or chargeprice"),
    ("Fisker", r"ocean", "no battery record in open-ev-data or chargeprice"),
    ("Lordstown Motors", r".", "no battery record in open-ev-data or chargeprice"),
    ("BYD", r"e6", "no battery record in open-ev-data or chargeprice for the e6"),
    ("Kandi", r".", "no battery record in open-ev-data or chargeprice"),
    ("Mercedes-Benz", r"smart fortwo", "no DC charging (AC only) and no battery record"),
)


@dataclass(frozen=True)
class LeftOut:
    """An EPA electric model of 2019-2024 that the library does not hold, and why."""

    make: str
    model: str
    years: tuple[int, ...]
    rows: tuple[int, ...]
    reason: str


@dataclass
class JoinReport:
    """Resolved decisions, refused ones and the EPA models without a preset."""

    resolved: list[Resolved] = field(default_factory=list)
    refused: list[tuple[Decision, str]] = field(default_factory=list)
    left_out: list[LeftOut] = field(default_factory=list)


def _matches(table, make: str, model: str) -> str | None:
    for entry in table:
        mk, pat = entry[0], entry[1]
        if _norm(mk) == _norm(make) and re.search(pat, model, flags=re.IGNORECASE):
            return entry[2] if len(entry) > 2 else ""
    return None


def join_all(src: Sources, decisions: tuple[Decision, ...] = DECISIONS) -> JoinReport:
    """Resolve every decision and list the EPA electric models of :data:`MODEL_YEARS` that no preset uses."""
    rep = JoinReport()
    used: set[int] = set()
    for d in decisions:
        try:
            r = resolve_decision(d, src)
        except JoinError as exc:
            rep.refused.append((d, str(exc)))
            continue
        rep.resolved.append(r)
        used.update(row.line for row in r.epa)
    models: dict[tuple[str, str], list[EpaRow]] = {}
    for row in src.epa:
        if MODEL_YEARS[0] <= row.model_year <= MODEL_YEARS[1]:
            models.setdefault((_norm(row.make), _norm(row.model)), []).append(row)
    for rows in models.values():
        rest = [r for r in rows if r.line not in used]
        if not rest:
            continue
        make, model = rest[0].make, rest[0].model
        if _matches(NOT_BEV, make, model) is not None:
            reason = "not battery-electric (plug-in hybrid or range extender)"
        elif _matches(NOT_PASSENGER, make, model) is not None:
            reason = "not a passenger vehicle on sale (robotaxi, autonomous test car or delivery van)"
        else:
            reason = _matches(LEFT_OUT_REASONS, make, model) or (
                "no reviewed join: no record names this configuration unambiguously (or not yet reviewed)" if not any(
                    r.line in used for r in rows) else "other model years or configurations of a library model")
        rep.left_out.append(LeftOut(make, model, tuple(sorted({r.model_year for r in rest})),
                                    tuple(r.line for r in rest), reason))
    rep.left_out.sort(key=lambda x: (_norm(x.make), _norm(x.model)))
    return rep
