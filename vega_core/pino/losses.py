"""Hybrid PINO loss as small callables (torch). All inputs are batched windows.

Shapes: ``theta`` (B, 6) in SI (order of :data:`~vega_core.pino.space.PARAM_NAMES`), ``z`` (B, 6) unit-cube
coordinates, ``v``/``a``/``p``/``mask`` (B, T) in m/s, m/s^2, W and {0, 1}; ``area`` (B,) m^2; ``sin_alpha``
(B, T) the road's sin(alpha) (> 0 uphill) or None for flat windows (the paper: the grade term is 0).

Predicted power is :func:`vega_core.energy.physics.battery_power_w` with its grade term ``m g v sin(alpha)``
when the window has a grade (logs with elevation, :attr:`~vega_core.pino.logs.DriveLog.sin_alpha`).

L = w_data * DataLoss + w_phys * EnergyResidual + w_range * RangePrior + w_prior * AnchorPrior
    (+ w_sup * SupervisedLoss on synthetic windows with known parameters)
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from vega_core.energy.physics import battery_power_w

P_SCALE_W = 10_000.0  #: power scale that makes the data term O(1), W


def predict_power(theta: torch.Tensor, v: torch.Tensor, a: torch.Tensor, area: torch.Tensor,
                  sin_alpha: torch.Tensor | None = None) -> torch.Tensor:
    """Battery power of each window from its parameters (paper eq. P_bat), W, shape (B, T).

    ``sin_alpha`` (B, T) adds the grade term; None is the paper's flat road (exactly the flat equation)."""
    c = [theta[:, k : k + 1] for k in range(6)]
    if sin_alpha is None:
        return battery_power_w(v, a, c[0], c[1], c[2], area[:, None], c[3], c[4], c[5])
    return battery_power_w(v, a, c[0], c[1], c[2], area[:, None], c[3], c[4], c[5], sin_alpha=sin_alpha)


def _masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return (x * mask).sum(-1) / mask.sum(-1).clamp(min=1.0)


class DataLoss:
    """``mean_t ((P_data - P_pred) / P_SCALE_W)^2`` over valid samples, averaged over the batch."""

    def __call__(self, p_pred, p, mask):
        return _masked_mean(((p - p_pred) / P_SCALE_W) ** 2, mask).mean()


class EnergyResidual:
    """Physics residual of the window's energy balance: ``((mean P_data - mean P_pred) / P_SCALE_W)^2``.

    The planner uses energies over segments, so the mean power over the window must be right even where
    instantaneous power is noisy or lags.
    """

    def __call__(self, p_pred, p, mask):
        return ((_masked_mean(p - p_pred, mask)) / P_SCALE_W).pow(2).mean()


@dataclass
class RangePrior:
    """Soft barrier keeping unit coordinates ``margin`` away from the range ends: sum relu(margin - z)^2 + ...

    Attributes
    ----------
    margin : float  distance from 0 and 1 (unit coordinates) below which the penalty starts
    """

    margin: float = 0.02

    def __call__(self, z):
        m = self.margin
        return ((torch.relu(m - z) ** 2 + torch.relu(z - (1.0 - m)) ** 2) / m**2).sum(-1).mean()


@dataclass
class AnchorPrior:
    """Smoothness/prior term ``sum_k ((z_k - z_ref_k) / sigma)^2``: keeps the estimate near a reference
    (the operator's estimate of the window in refinement).

    It only matters along directions the data cannot see, e.g. the exact (m, eta, 1/mu, Cd) scaling degeneracy.

    Attributes
    ----------
    sigma : float  width of the prior in unit coordinates
    """

    sigma: float = 0.1

    def __call__(self, z, z_ref):
        return (((z - z_ref) / self.sigma) ** 2).sum(-1).mean()


class SupervisedLoss:
    """``sum_k (z_k - z_true_k)^2``; only for synthetic windows whose parameters are known."""

    def __call__(self, z, z_true, known):
        return ((((z - z_true) ** 2).sum(-1)) * known).sum() / known.sum().clamp(min=1.0)


@dataclass
class HybridLoss:
    """The weighted sum of the terms above.

    Attributes
    ----------
    w_data : float   weight of the data term (1)
    w_phys : float   lambda of the energy-balance physics residual
    w_range : float  weight of the range prior
    w_prior : float  weight of the anchor/smoothness prior (0 in operator training)
    w_sup : float    weight of the supervised term on synthetic windows (operator training only)
    """

    w_data: float = 1.0
    w_phys: float = 0.5
    w_range: float = 1e-3
    w_prior: float = 0.0
    w_sup: float = 1.0

    def __post_init__(self) -> None:
        self.data, self.phys, self.range_, self.prior, self.sup = (
            DataLoss(), EnergyResidual(), RangePrior(), AnchorPrior(), SupervisedLoss())

    def __call__(self, z, theta, v, a, p, mask, area, z_ref=None, z_true=None, known=None, sin_alpha=None):
        """Returns ``(total, parts)``; ``parts`` maps term name -> detached float. ``sin_alpha`` (B, T) or None
        (flat): the road grade the data and physics terms see."""
        p_pred = predict_power(theta, v, a, area, sin_alpha)
        parts = {"data": self.data(p_pred, p, mask), "phys": self.phys(p_pred, p, mask),
                 "range": self.range_(z)}
        total = self.w_data * parts["data"] + self.w_phys * parts["phys"] + self.w_range * parts["range"]
        if z_ref is not None and self.w_prior > 0:
            parts["prior"] = self.prior(z, z_ref)
            total = total + self.w_prior * parts["prior"]
        if z_true is not None and known is not None and self.w_sup > 0:
            parts["sup"] = self.sup(z, z_true, known)
            total = total + self.w_sup * parts["sup"]
        return total, {k: float(x.detach()) for k, x in parts.items()}
