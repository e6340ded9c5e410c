"""The one charge model: how long charging takes, for a vehicle, at a given site.

Vehicle curve
-------------
A vehicle's charging curve is given as cumulative minutes ``T_cum(b)`` from 0 % to ``b`` % (paper, Sec. V-A:
``T_cum(b) = w . [b, b^2, b^3, b^4, b^5]`` for the Tesla Model 3 LR; :class:`PolynomialChargingCurve`), or as a
measured table (:class:`TabulatedChargingCurve`). Its battery-side power at SoC ``b`` follows from the slope:
``P_veh(b) = (B / 100) / (dT_cum/db / 60)`` kW for a usable capacity ``B`` kWh (1 % of SoC is ``B / 100`` kWh).
The paper's curve peaks at 208 kW near 20 % and falls to 47 kW at 80 % with ``B = 75`` kWh. A vehicle with its
own curve (``VehicleParams.charge_curve``: measured power, kW, at SoC points) charges along it instead:
:func:`curve_from_power_kw` integrates ``T_cum(b) = 60 (B/100) int_0^b ds / P(s)`` with the vehicle's ``B``
(:func:`vehicle_curve`; the planners' tables take it, :func:`vega_core.planners.simulate.charging_table`).

Site power
----------
At a site of rated power ``site_kw`` the power is

    P(b) = min(P_veh(b), site_kw, dc_max_kw)                                                         (kW)

so ``dT/db = max(dT_veh/db, 60 B / (100 min(site_kw, dc_max_kw)))`` min per %, integrated on the
:data:`GRID_PCT` grid (:func:`capped_grid`). The site's rating is taken as the power into the battery (DC fast
charging: the charger's DC output; its AC-side losses change the energy bought, not the charging time). A site
without a rating gets :data:`DEFAULT_SITE_KW`. With ``site_power=False`` (the paper's setting) every site
charges along the vehicle curve alone.

:func:`site_charging` builds, for one graph and vehicle, the per-node table that every planner uses: the
rows of distinct effective caps (``grids`` (K, G) cumulative minutes, one row per distinct cap; caps at or
above the vehicle's peak share the uncapped row) and ``curve_of`` (N,) the row of each node. The exact
searches (:mod:`vega_core.planners.label_kernel`, :mod:`vega_core.planners.kernels`), the Trip
re-simulation and the RL environment all read the same table.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

CHARGE_STEP_PCT = 5.0  #: SoC gained per charge action, % (paper: Delta b_chg = 5)
CHARGE_CAP_PCT = 80.0  #: default charge cap b_max, %
#: tabulation step of charging curves, % (interpolation error of the paper's curve < 1e-6 min)
GRID_PCT = 0.01
#: power of a site whose list gives none, kW: a V2 Supercharger stall (150 kW), the most common rating
#: below the V3 250 kW class in the 2022 and 2026 lists; every site of the shipped lists has a rating
DEFAULT_SITE_KW = 150.0


@dataclass(frozen=True)
class PolynomialChargingCurve:
    """Cumulative charging time ``T_cum(b) = sum_k w_k b^k`` (k = 1..5), minutes; b in %.

    The default coefficients are the paper's Tesla Model 3 LR fit (Sec. V-A).
    """

    w: tuple[float, ...] = (5.123e-1, -1.889e-2, 5.136e-4, -5.500e-6, 2.461e-8)
    name: str = "tesla-model3-lr-paper"

    def cumulative_min(self, soc_pct):
        b = np.asarray(soc_pct, dtype=np.float64)
        out = np.zeros_like(b)
        for k, wk in enumerate(self.w, start=1):
            out = out + wk * b**k
        return out

    def charge_time_min(self, soc_from_pct, soc_to_pct):
        """Minutes to charge from ``soc_from_pct`` to ``soc_to_pct`` (vectorised)."""
        return self.cumulative_min(soc_to_pct) - self.cumulative_min(soc_from_pct)


@dataclass(frozen=True)
class TabulatedChargingCurve:
    """Cumulative charging time interpolated from a measured table (SoC %, minutes), e.g. a real curve."""

    soc_pct: tuple[float, ...]
    minutes: tuple[float, ...]
    name: str = "tabulated"

    def __post_init__(self) -> None:
        s = np.asarray(self.soc_pct)
        t = np.asarray(self.minutes)
        if s.shape != t.shape or s.size < 2 or np.any(np.diff(s) <= 0) or np.any(np.diff(t) < 0):
            raise ValueError("tabulated charging curve needs increasing SoC and non-decreasing minutes")

    def cumulative_min(self, soc_pct):
        return np.interp(np.asarray(soc_pct, dtype=np.float64), self.soc_pct, self.minutes)

    def charge_time_min(self, soc_from_pct, soc_to_pct):
        return self.cumulative_min(soc_to_pct) - self.cumulative_min(soc_from_pct)


DEFAULT_CHARGING_CURVE = PolynomialChargingCurve()


def charge_step(soc_pct: float, cap_pct: float = CHARGE_CAP_PCT, step_pct: float = CHARGE_STEP_PCT) -> float:
    """SoC after one charge action: ``min(cap, b + step)``. Raises when ``soc_pct >= cap_pct``."""
    if soc_pct >= cap_pct:
        raise ValueError(f"charge action masked: SoC {soc_pct:.2f}% is already at or above the cap {cap_pct}%")
    return min(cap_pct, soc_pct + step_pct)


# ---------------------------------------------------------------------------- tabulation and site power
def soc_grid() -> np.ndarray:
    """The tabulation SoC grid, 0..100 % every :data:`GRID_PCT` (G,) float64 (one shared read-only array)."""
    return _SOC_GRID


_SOC_GRID = np.linspace(0.0, 100.0, int(round(100.0 / GRID_PCT)) + 1)
_SOC_GRID.flags.writeable = False


def tabulate(curve) -> np.ndarray:
    """Cumulative minutes of ``curve`` on :func:`soc_grid` (G,) float64."""
    return np.ascontiguousarray(curve.cumulative_min(soc_grid()), dtype=np.float64)


def power_kw(curve, battery_kwh: float, soc_pct) -> np.ndarray:
    """Battery-side charging power of ``curve`` at ``soc_pct``, kW: ``(B/100) / (dT/db / 60)``.

    The slope is the finite difference over one :data:`GRID_PCT` step (centred where possible).
    """
    b = np.asarray(soc_pct, dtype=np.float64)
    h = GRID_PCT / 2.0
    lo, hi = np.clip(b - h, 0.0, 100.0), np.clip(b + h, 0.0, 100.0)
    slope = (curve.cumulative_min(hi) - curve.cumulative_min(lo)) / np.maximum(hi - lo, 1e-12)  # min per %
    return battery_kwh / 100.0 * 60.0 / np.maximum(slope, 1e-12)


def capped_grid(grid: np.ndarray, battery_kwh: float, cap_kw: float) -> np.ndarray:
    """Cumulative minutes (G,) of the tabulated curve ``grid`` with the power capped at ``cap_kw`` (kW)."""
    if not (np.isfinite(cap_kw) and cap_kw > 0):
        raise ValueError(f"charging power cap must be a positive number of kW, got {cap_kw!r}")
    slope = np.diff(grid) / GRID_PCT  # min per %
    floor = 60.0 * battery_kwh / (100.0 * cap_kw)  # min per % at cap_kw
    out = np.empty_like(grid)
    out[0] = grid[0]
    np.cumsum(np.maximum(slope, floor) * GRID_PCT, out=out[1:])
    out[1:] += grid[0]
    return out


@dataclass(frozen=True)
class SiteCharging:
    """Per-node charging table of one graph for one vehicle (what every planner reads).

    Attributes
    ----------
    curve_of : (N,) int32     row of ``grids`` of each node (0 for nodes without a charger)
    grids : (K, G) float64    cumulative charging minutes on :func:`soc_grid`, one row per distinct power cap
    cap_kw : (K,) float64     power cap of each row, kW (``inf``: the vehicle curve alone)
    curve : object            the vehicle curve (row 0 when uncapped) for exact re-simulation
    """

    curve_of: np.ndarray
    grids: np.ndarray
    cap_kw: np.ndarray
    curve: object

    def charge_time_min(self, node: int, soc_from_pct: float, soc_to_pct: float) -> float:
        """Minutes to charge from ``soc_from_pct`` to ``soc_to_pct`` at ``node``."""
        k = int(self.curve_of[node])
        if not np.isfinite(self.cap_kw[k]):  # the vehicle curve itself: exact, as the paper
            return float(self.curve.charge_time_min(soc_from_pct, soc_to_pct))
        s = soc_grid()
        return float(np.interp(soc_to_pct, s, self.grids[k]) - np.interp(soc_from_pct, s, self.grids[k]))

    def power_kw_at(self, node: int, soc_pct: float, battery_kwh: float) -> float:
        """Charging power at ``node`` and ``soc_pct``, kW."""
        k = int(self.curve_of[node])
        p = float(power_kw(self.curve, battery_kwh, soc_pct))
        return min(p, float(self.cap_kw[k]))


def site_charging(node_site_kw: np.ndarray, battery_kwh: float, curve=None, dc_max_kw: float | None = None,
                  site_power: bool = True) -> SiteCharging:
    """Build the :class:`SiteCharging` table.

    Parameters
    ----------
    node_site_kw : (N,) float
        Rated power of the charger at each node, kW: > 0 a rated site, 0 or NaN a charger without a rating
        (gets :data:`DEFAULT_SITE_KW`); entries of non-charger nodes are never read.
    battery_kwh : float
        Usable capacity, kWh.
    curve : charging curve, optional
        The vehicle curve (default: the paper's Model 3 LR curve).
    dc_max_kw : float, optional
        The vehicle's DC maximum, kW (None: none beyond the curve).
    site_power : bool
        False: the paper's setting, every site charges along the vehicle curve.
    """
    curve = curve or DEFAULT_CHARGING_CURVE
    kw = np.asarray(node_site_kw, dtype=np.float64)
    kw = np.where(np.isfinite(kw) & (kw > 0), kw, DEFAULT_SITE_KW)
    base = tabulate(curve)
    n = kw.shape[0]
    if not site_power:
        return SiteCharging(np.zeros(n, np.int32), base[None, :].copy(), np.array([np.inf]), curve)
    peak = float(np.max(power_kw(curve, battery_kwh, soc_grid())))
    eff = np.minimum(kw, float(dc_max_kw) if dc_max_kw else np.inf)
    eff = np.where(eff >= peak, np.inf, eff)  # a cap at or above the curve's peak never binds
    finite = np.unique(eff[np.isfinite(eff)])
    caps = np.concatenate([[np.inf], finite])  # row 0: the vehicle curve alone
    inv = np.where(np.isfinite(eff), 1 + np.searchsorted(finite, np.where(np.isfinite(eff), eff, 0.0)), 0)
    grids = np.stack([base if not np.isfinite(c) else capped_grid(base, battery_kwh, c) for c in caps])
    return SiteCharging(inv.astype(np.int32), np.ascontiguousarray(grids), caps.astype(np.float64), curve)


def efficient_stop_soc(table: SiteCharging, node: int, from_pct: float, overhead_min: float, cap_pct: float,
                       step_pct: float = 0.1) -> float:
    """The departure SoC (%) of the stop from ``from_pct`` at ``node`` with the least time per % charged,
    per-stop overhead included: ``argmin_L (overhead + T(from -> L)) / (L - from)`` over ``(from, cap]``.

    This is the marginal value theorem of a long trip made of repeated stops at sites like this one: at the
    optimum the marginal charging time per % equals the stop's average, so charging less wastes overheads and
    charging more buys slow percent. With no overhead the level is where the curve is fastest on average.
    Returns ``cap_pct`` when ``from_pct >= cap_pct``.
    """
    if from_pct >= cap_pct - step_pct:
        return float(cap_pct)
    levels = np.arange(from_pct + step_pct, cap_pct + 1e-9, step_pct)
    k = int(table.curve_of[node])
    s = soc_grid()
    t = np.interp(levels, s, table.grids[k]) - np.interp(from_pct, s, table.grids[k])
    return float(levels[int(np.argmin((overhead_min + t) / (levels - from_pct)))])


# ---------------------------------------------------------------------------- a vehicle's own curve
#: power floor of a measured curve, kW: a curve ending at 0 kW at 100 % still charges in finite time
MIN_CURVE_KW = 1.0
#: SoC step of the tabulated minutes of a measured power curve, % (exact at the measured points)
POWER_CURVE_STEP_PCT = 0.25


def curve_from_power_kw(points, battery_kwh: float, name: str = "vehicle",
                        step_pct: float = POWER_CURVE_STEP_PCT) -> TabulatedChargingCurve:
    """The charging curve of a measured DC power curve ``P(b)``: cumulative minutes on a fine SoC grid.

    Parameters
    ----------
    points : sequence of (soc_pct, kW)
        Battery-side charging power (kW) at SoC (%), strictly increasing SoC; linear in between and constant
        beyond the first / last point (as the published curves are drawn). Powers below :data:`MIN_CURVE_KW`
        count as that floor.
    battery_kwh : float
        Usable capacity ``B``, kWh: 1 % of SoC is ``B / 100`` kWh, so the same kW curve takes longer per % on a
        bigger battery.
    name : str
        Label of the curve.
    step_pct : float
        Tabulation step, %; the measured SoC points are always grid points.

    Returns
    -------
    TabulatedChargingCurve
        ``T_cum(b) = 60 (B/100) integral_0^b ds / P(s)`` minutes, integrated exactly for the piecewise-linear
        ``P`` (``ds (ln P1 - ln P0) / (P1 - P0)`` per step), so :func:`power_kw` of it returns ``P`` to within the
        grid step.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or np.any(np.diff(pts[:, 0]) <= 0):
        raise ValueError("a power curve needs >= 2 (soc_pct, kW) points with increasing SoC")
    if not (np.isfinite(battery_kwh) and battery_kwh > 0):
        raise ValueError(f"battery capacity must be a positive number of kWh, got {battery_kwh!r}")
    grid = np.union1d(np.linspace(0.0, 100.0, int(round(100.0 / step_pct)) + 1),
                      np.clip(pts[:, 0], 0.0, 100.0))
    p = np.maximum(np.interp(grid, pts[:, 0], pts[:, 1]), MIN_CURVE_KW)
    p0, p1, ds = p[:-1], p[1:], np.diff(grid)
    same = np.isclose(p0, p1, rtol=1e-12, atol=0.0)
    inv_mean = np.where(same, 1.0 / p0, np.log(p1 / p0) / np.where(same, 1.0, p1 - p0))  # mean of 1/P, 1/kW
    minutes = np.concatenate(([0.0], np.cumsum(60.0 * battery_kwh / 100.0 * ds * inv_mean)))
    return TabulatedChargingCurve(tuple(float(x) for x in grid), tuple(float(x) for x in minutes), name)


@lru_cache(maxsize=256)
def _vehicle_curve(points: tuple, battery_kwh: float, name: str) -> TabulatedChargingCurve:
    return curve_from_power_kw(points, battery_kwh, name)


def vehicle_curve(vehicle) -> TabulatedChargingCurve | None:
    """The vehicle's own charging curve (its ``charge_curve`` power points with its ``battery_kwh``), None when it
    has none (then the planners use :data:`DEFAULT_CHARGING_CURVE`). The same object for the same vehicle data
    (cached), so the per-graph tables that key on the curve are reused."""
    pts = getattr(vehicle, "charge_curve", None)
    if pts is None:
        return None
    return _vehicle_curve(tuple(pts), float(vehicle.battery_kwh), f"{vehicle.name} (own curve)")
