"""The documented rules for what the data do not give: drivetrain efficiencies, auxiliary load, charger losses,
frontal area and the generic charging-curve shape.

The EPA, open-ev-data and chargeprice records give mass, road load, battery and charging; none gives the
drivetrain efficiency ``eta``, the regenerative recovery ``mu``, the auxiliary power ``P_aux`` or the wall-to-battery
charger efficiency. They come from one rule per drivetrain class (:data:`DRIVETRAIN_RULES`), built from the
component defaults of NREL's FASTSim BEV model (``fastsim/params.py`` and the FASTSim vehicle file of the 2022
Model 3 in the mirror, ``vehicles/fastsim_2022_Tesla_Model_3_RWD.csv``):

- battery one-way efficiency ``sqrt(essRoundTripEff) = sqrt(0.97) = 0.985``;
- transmission (single reduction gear) ``transEff = 0.98``;
- motor + inverter: FASTSim's modern motor map (``large_baseline_eff`` + 0.01, peak 0.95) at the load a motor
  carries in cycle and cruise driving, about 10 % of its rated power for one motor (map value 0.92); with two motors
  sharing the load each runs near 5 % (map value 0.89);
- regenerative braking: FASTSim's ``maxRegen = 0.98`` of the braking energy through the same chain backwards;
- ``chg_eff = 0.86``, FASTSim's charger efficiency for plug-in vehicles (the mirror's Model 3 file: ``chgEff 0.86``);
- ``P_aux``: 1,046 W, the paper's PINO estimate from the mirror's real Model 3 drive (the only auxiliary load
  measured in this project, mild weather, climate control on); ``--ambient-c`` (terrain/weather issue) replaces it
  by temperature. The EPA dynamometer cycles run with climate control off: :data:`TEST_AUX_W`, FASTSim's
  ``auxKw = 0.25`` kW of the 2022 Model 3, is what ``vega vehicles validate`` uses.

A PINO estimate from the user's own logs replaces ``eta``, ``mu`` and ``P_aux_w`` (a vehicle file
``{"preset": NAME, "eta": ..., "mu": ..., "P_aux_w": ...}``, see :func:`vega_core.vehicles.load.load_vehicle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: FASTSim BEV component defaults the rules are built from (see the module docstring)
FASTSIM_BATTERY_ROUND_TRIP = 0.97
FASTSIM_TRANSMISSION = 0.98
FASTSIM_MAX_REGEN = 0.98
FASTSIM_CHARGER = 0.86
FASTSIM_MOTOR_ONE = 0.92  #: modern motor map at ~10 % of rated power (one motor carries the load)
FASTSIM_MOTOR_TWO = 0.89  #: ... at ~5 % of rated power (two motors share it)
#: planning auxiliary load, W: the paper's PINO estimate of the mirror's Model 3 drive (Table IV)
PLANNING_AUX_W = 1046.0
#: auxiliary load of the EPA dynamometer tests (climate control off), W: FASTSim's 2022 Model 3 ``auxKw``
TEST_AUX_W = 250.0


@dataclass(frozen=True)
class DrivetrainRule:
    """``eta``, ``mu``, ``P_aux_w`` and the charger efficiency of one drivetrain class, with their basis."""

    drivetrain: str
    motors: int
    eta: float
    mu: float
    P_aux_w: float
    charger_efficiency: float
    basis: str


def _rule(drivetrain: str, motors: int, motor_eff: float, what: str) -> DrivetrainRule:
    chain = math.sqrt(FASTSIM_BATTERY_ROUND_TRIP) * motor_eff * FASTSIM_TRANSMISSION
    return DrivetrainRule(
        drivetrain, motors, eta=round(chain, 3), mu=round(FASTSIM_MAX_REGEN * chain, 3), P_aux_w=PLANNING_AUX_W,
        charger_efficiency=FASTSIM_CHARGER,
        basis=(f"{what}: eta = sqrt({FASTSIM_BATTERY_ROUND_TRIP}) battery x {motor_eff} motor+inverter x "
               f"{FASTSIM_TRANSMISSION} gear; mu = {FASTSIM_MAX_REGEN} regen share x the same chain (FASTSim BEV "
               f"defaults); P_aux = {PLANNING_AUX_W:g} W (paper PINO, Model 3 drive); charger "
               f"{FASTSIM_CHARGER} (FASTSim chg_eff)"))


#: one rule per drivetrain class (``FWD``, ``RWD``: one motor; ``AWD``: two or more)
DRIVETRAIN_RULES: dict[str, DrivetrainRule] = {r.drivetrain: r for r in [
    _rule("FWD", 1, FASTSIM_MOTOR_ONE, "one motor, front axle"),
    _rule("RWD", 1, FASTSIM_MOTOR_ONE, "one motor, rear axle"),
    _rule("AWD", 2, FASTSIM_MOTOR_TWO, "two or more motors sharing the load"),
]}

#: EPA ``Drive System Description`` -> drivetrain class
EPA_DRIVE_CLASS = {
    "2-Wheel Drive, Front": "FWD",
    "2-Wheel Drive, Rear": "RWD",
    "All Wheel Drive": "AWD",
    "4-Wheel Drive": "AWD",
    "Part-time 4-Wheel Drive": "AWD",
}


def drivetrain_class(epa_drive: str) -> str:
    """The drivetrain class of an EPA drive description (ValueError for an unknown one)."""
    try:
        return EPA_DRIVE_CLASS[epa_drive]
    except KeyError:
        raise ValueError(f"unknown EPA drive description {epa_drive!r}; known: {sorted(EPA_DRIVE_CLASS)}") from None


# ---------------------------------------------------------------------------- frontal area
#: frontal area per width x height, calibrated on the one measured frontal area in the mirror: FASTSim's 2.22 m^2
#: for the Tesla Model 3 against open-ev-data's 1,933 mm x 1,440 mm (0.798)
FRONTAL_AREA_FACTOR = 0.80


def frontal_area_m2(width_mm: float, height_mm: float) -> float:
    """``A = FRONTAL_AREA_FACTOR * width * height``, m^2."""
    return FRONTAL_AREA_FACTOR * width_mm * height_mm / 1e6


# ---------------------------------------------------------------------------- generic charging curve
#: SoC points (%) of the generic curve shape
GENERIC_CURVE_SOC = tuple(float(s) for s in range(0, 101, 5))
#: chargeprice curves with a DC maximum below this are left out of the generic shape (motorbikes, old cars), kW
GENERIC_CURVE_MIN_KW = 40.0


def clean_curve(curve) -> tuple[tuple[float, float], ...]:
    """DC curve points (SoC %, kW) sorted by SoC, one per SoC (the last power given there), SoC clipped to
    0..100 %, power to >= 0 (the library's rule for every chargeprice curve)."""
    by_soc: dict[float, float] = {}
    for s, p in curve:
        by_soc[min(max(float(s), 0.0), 100.0)] = max(float(p), 0.0)
    return tuple(sorted(by_soc.items()))
