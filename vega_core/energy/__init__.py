"""Physics energy model (SI inside): vehicle parameters, battery power, segment energy, charging.

A vehicle by name or file is :func:`vega_core.vehicles.load.load_vehicle` (the vehicles import this package,
not the other way round)."""

from vega_core.energy.physics import (
    CHARGE_CAP_PCT,
    CHARGE_STEP_PCT,
    DEFAULT_CHARGING_CURVE,
    G_M_S2,
    RHO_AIR_KG_M3,
    PolynomialChargingCurve,
    TabulatedChargingCurve,
    VehicleParams,
    battery_power_w,
    charge_step,
    list_presets,
    mechanical_power_w,
    segment_energy_kwh,
    segment_power_w,
    soc_after_move_pct,
    vehicle_battery_power_w,
)

__all__ = [
    "CHARGE_CAP_PCT", "CHARGE_STEP_PCT", "DEFAULT_CHARGING_CURVE", "G_M_S2", "RHO_AIR_KG_M3",
    "PolynomialChargingCurve", "TabulatedChargingCurve", "VehicleParams", "battery_power_w", "charge_step",
    "list_presets", "mechanical_power_w", "segment_energy_kwh", "segment_power_w",
    "soc_after_move_pct", "vehicle_battery_power_w",
]
