"""The EPA coast-down curve ``F(v) = A + B v + C v^2`` (lbf, mph) mapped to the physics model's ``Crr`` and ``Cd A``.

Units
-----
``F_N(v) = f0 + f1 v + f2 v^2`` with ``v`` in m/s: ``f0 = A * LBF_N``, ``f1 = B * LBF_N / MPH_MS``,
``f2 = C * LBF_N / MPH_MS^2`` (1 lbf = 4.448 222 N, 1 mph = 0.447 04 m/s, 1 lb = 0.453 592 37 kg).

Where the B·v term goes
-----------------------
The physics model (:mod:`vega_core.energy.physics`, the one model every planner uses) has a constant rolling force
``Crr m g`` and an aerodynamic force ``1/2 rho Cd A v^2``, no term linear in ``v``. The EPA curve's ``B v`` (tyre
rolling resistance that grows with speed, driveline and bearing drag) is therefore *split* between the two by a
least-squares fit over the speed range the coefficients were measured on: ``Crr`` and ``Cd A`` minimise

    integral over [V_FIT_LO, V_FIT_HI] of ( Crr m g + 1/2 rho Cd A v^2 - F_EPA(v) )^2 dv,

which is the L2 projection of ``f1 v`` on ``{1, v^2}``: ``f1 v ~ d0 + d2 v^2`` (:func:`fit_roadload`), so
``Crr = (f0 + d0) / (m g)`` and ``Cd A = 2 (f2 + d2) / rho``. With ``m`` the equivalent test weight (the mass the
coefficients were measured and dyno-set with) the fitted curve is the EPA curve to within the recorded residual
(RMS and worst case over the range, N and % of ``F``). Folding ``B v`` into ``Crr`` or into ``Cd A`` at one
reference speed instead would be exact at that speed only and up to several percent off at the others, and the
drive cycles and the planners' edge speeds span the whole range; a third physics term would change every
planner for a 1-2 % effect, see ``docs/vehicles.md``.

The range is 15-115 km/h, the coast-down's own speed range (SAE J2263 coasts from 115 to 15 km/h): it covers
the UDDS and HWFET cycles (peaks 91 and 96 km/h) and highway edges up to 115 km/h; faster edges extrapolate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vega_core.energy.physics import G_M_S2, RHO_AIR_KG_M3

LBF_N = 4.4482216152605  #: newtons per pound-force
MPH_MS = 0.44704  #: m/s per mph
LB_KG = 0.45359237  #: kg per pound
KMH_MS = 1.0 / 3.6  #: m/s per km/h
#: speed range of the least-squares split of ``B v``, m/s (the coast-down's 15-115 km/h)
V_FIT_LO_MS = 15.0 * KMH_MS
V_FIT_HI_MS = 115.0 * KMH_MS
#: plausible fitted values; a configuration outside is left out as a data-entry error (e.g. C x 10)
CDA_RANGE_M2 = (0.30, 2.5)
CRR_RANGE = (0.003, 0.025)


def abc_to_si(a_lbf: float, b_lbf_mph: float, c_lbf_mph2: float) -> tuple[float, float, float]:
    """EPA road-load coefficients in SI: ``(f0 N, f1 N/(m/s), f2 N/(m/s)^2)`` of ``F = f0 + f1 v + f2 v^2``."""
    return a_lbf * LBF_N, b_lbf_mph * LBF_N / MPH_MS, c_lbf_mph2 * LBF_N / MPH_MS**2


@dataclass(frozen=True)
class RoadLoadFit:
    """``Crr`` and ``Cd A`` of one coast-down curve, with what the fit leaves out.

    Attributes
    ----------
    Crr : float             rolling-resistance coefficient (-) at mass ``m_kg``
    CdA_m2 : float          drag area ``Cd A``, m^2
    m_kg : float            the mass used (equivalent test weight), kg
    f0_n, f1_n_per_ms, f2_n_per_ms2 : float   the EPA curve in SI
    v_lo_ms, v_hi_ms : float  the fit's speed range, m/s
    rms_residual_n : float  RMS of ``F_fit - F_EPA`` over the range, N
    max_residual_n : float  largest ``|F_fit - F_EPA|`` over the range, N
    rel_rms_residual : float  ``rms_residual_n`` over the RMS of ``F_EPA`` on the range (-)
    """

    Crr: float
    CdA_m2: float
    m_kg: float
    f0_n: float
    f1_n_per_ms: float
    f2_n_per_ms2: float
    v_lo_ms: float
    v_hi_ms: float
    rms_residual_n: float
    max_residual_n: float
    rel_rms_residual: float

    def force_n(self, v_ms):
        """The fitted road-load force at ``v_ms``, N: ``Crr m g + 1/2 rho Cd A v^2``."""
        v = np.asarray(v_ms, dtype=np.float64)
        return self.Crr * self.m_kg * G_M_S2 + 0.5 * RHO_AIR_KG_M3 * self.CdA_m2 * v**2

    def epa_force_n(self, v_ms):
        """The EPA coast-down force at ``v_ms``, N: ``f0 + f1 v + f2 v^2``."""
        v = np.asarray(v_ms, dtype=np.float64)
        return self.f0_n + self.f1_n_per_ms * v + self.f2_n_per_ms2 * v**2

    @property
    def plausible(self) -> bool:
        """``Cd A`` and ``Crr`` inside :data:`CDA_RANGE_M2` and :data:`CRR_RANGE`."""
        return CDA_RANGE_M2[0] <= self.CdA_m2 <= CDA_RANGE_M2[1] and CRR_RANGE[0] <= self.Crr <= CRR_RANGE[1]


def _moment(k: int, lo: float, hi: float) -> float:
    """``integral_lo^hi v^k dv``."""
    return (hi ** (k + 1) - lo ** (k + 1)) / (k + 1)


def fit_roadload(a_lbf: float, b_lbf_mph: float, c_lbf_mph2: float, m_kg: float,
                 v_lo_ms: float = V_FIT_LO_MS, v_hi_ms: float = V_FIT_HI_MS) -> RoadLoadFit:
    """``Crr`` and ``Cd A`` whose ``Crr m g + 1/2 rho Cd A v^2`` is the least-squares match of the EPA curve.

    Parameters
    ----------
    a_lbf, b_lbf_mph, c_lbf_mph2 : float
        EPA target coefficients A (lbf), B (lbf/mph), C (lbf/mph^2).
    m_kg : float
        Mass, kg (the equivalent test weight: ``Crr`` is the rolling force per unit weight at this mass).
    v_lo_ms, v_hi_ms : float
        Speed range of the fit, m/s (default: the coast-down's 15-115 km/h).

    Returns
    -------
    RoadLoadFit
        The split ``B v ~ d0 + d2 v^2`` minimises ``integral (B v - d0 - d2 v^2)^2 dv`` on the range (normal
        equations of the moments ``M_k = integral v^k dv``), exactly the least-squares fit of the whole curve.
    """
    if not (m_kg > 0 and 0 <= v_lo_ms < v_hi_ms):
        raise ValueError(f"need a positive mass and 0 <= v_lo < v_hi, got m={m_kg!r}, [{v_lo_ms!r}, {v_hi_ms!r}]")
    f0, f1, f2 = abc_to_si(a_lbf, b_lbf_mph, c_lbf_mph2)
    lo, hi = float(v_lo_ms), float(v_hi_ms)
    m = [_moment(k, lo, hi) for k in range(9)]
    gram = np.array([[m[0], m[2]], [m[2], m[4]]])
    d0, d2 = np.linalg.solve(gram, f1 * np.array([m[1], m[3]]))
    alpha, beta = f0 + d0, f2 + d2  # N and N/(m/s)^2
    # residual r(v) = d0 + d2 v^2 - f1 v (the fitted minus the EPA curve): its exact L2 norm and a dense maximum
    r2 = (d0 * d0 * m[0] + d2 * d2 * m[4] + f1 * f1 * m[2] + 2 * d0 * d2 * m[2] - 2 * d0 * f1 * m[1]
          - 2 * d2 * f1 * m[3])
    span = hi - lo
    rms = float(np.sqrt(max(r2, 0.0) / span))
    v = np.linspace(lo, hi, 1001)
    worst = float(np.max(np.abs(d0 + d2 * v**2 - f1 * v)))
    f_rms = float(np.sqrt(np.mean((f0 + f1 * v + f2 * v**2) ** 2)))
    return RoadLoadFit(Crr=float(alpha / (m_kg * G_M_S2)), CdA_m2=float(2.0 * beta / RHO_AIR_KG_M3), m_kg=float(m_kg),
                       f0_n=f0, f1_n_per_ms=f1, f2_n_per_ms2=f2, v_lo_ms=lo, v_hi_ms=hi, rms_residual_n=rms,
                       max_residual_n=worst, rel_rms_residual=rms / f_rms if f_rms > 0 else float("nan"))
