"""A small 1-D Fourier neural operator mapping a drive window to the six vehicle parameters.

Input per time step (1 Hz after block-averaging a 10 Hz log), channels ``C_IN = 7``::

    v/30, a/3, P/P_SCALE_W, v a / 30, (v/30)^3, [P>0] , A/2.5     (A: fixed frontal area, m^2)

On a log with a road grade, ``a`` is :func:`operator_accel` = a + g sin(alpha), the along-road specific force
of inertia and grade together (the operator has no separate grade channel; the shipped checkpoint was
trained so on the BMW i3 trips). The physics terms of the loss take sin(alpha) separately.

``lift`` (1x1 conv, C_IN -> width) -> ``n_layers`` FNO blocks (spectral conv on the lowest ``modes`` Fourier
modes + 1x1 conv, GELU) -> masked mean over time -> MLP -> 6 logits -> sigmoid -> unit coordinates z ->
parameters inside :data:`~vega_core.pino.space.PARAM_RANGES`. The spectral layers make the map
resolution- and length-independent: any window length works at inference.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from vega_core.energy.physics import G_M_S2
from vega_core.pino.losses import P_SCALE_W

C_IN = 7  #: input channels, see the module docstring


@dataclass(frozen=True)
class OperatorConfig:
    """Architecture of :class:`ParamOperator`.

    Attributes
    ----------
    width : int     channels inside the FNO blocks
    modes : int     Fourier modes kept per spectral convolution
    n_layers : int  number of FNO blocks
    hidden : int    width of the MLP head
    """

    width: int = 24
    modes: int = 24
    n_layers: int = 3
    hidden: int = 64

    def to_dict(self) -> dict:
        return asdict(self)


class SpectralConv1d(nn.Module):
    """``x -> irfft(W * rfft(x)[:modes])``; complex weights ``W`` of shape (in, out, modes), stored as real pairs.

    Shapes: input (B, in, T) -> output (B, out, T).
    """

    def __init__(self, c_in: int, c_out: int, modes: int) -> None:
        super().__init__()
        self.modes = modes
        scale = 1.0 / (c_in * c_out)
        self.weight = nn.Parameter(scale * torch.randn(c_in, c_out, modes, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        t = x.shape[-1]
        xf = torch.fft.rfft(x, dim=-1)
        k = min(self.modes, xf.shape[-1])
        w = torch.view_as_complex(self.weight[:, :, :k].contiguous())
        out = torch.zeros(x.shape[0], w.shape[1], xf.shape[-1], dtype=xf.dtype, device=x.device)
        out[:, :, :k] = torch.einsum("bik,iok->bok", xf[:, :, :k], w)
        return torch.fft.irfft(out, n=t, dim=-1)


class FNOBlock(nn.Module):
    """``GELU(SpectralConv1d(x) + Conv1x1(x))``, shape (B, width, T) -> (B, width, T)."""

    def __init__(self, width: int, modes: int) -> None:
        super().__init__()
        self.spectral = SpectralConv1d(width, width, modes)
        self.pointwise = nn.Conv1d(width, width, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return nn.functional.gelu(self.spectral(x) + self.pointwise(x))


def operator_accel(a_ms2, sin_alpha=None):
    """The operator's acceleration channel, m/s^2, shape of ``a_ms2``: ``a + g sin(alpha)`` (inertia and grade
    per unit mass: ``m a v + m g v sin(alpha)`` of eq. P_m is ``m v`` times it), or ``a_ms2`` itself when
    ``sin_alpha`` is None (flat). numpy or torch."""
    return a_ms2 if sin_alpha is None else a_ms2 + G_M_S2 * sin_alpha


def window_features(v: torch.Tensor, a: torch.Tensor, p: torch.Tensor, area: torch.Tensor) -> torch.Tensor:
    """Operator input, shape (B, C_IN, T), from v (B, T) m/s, a (B, T) m/s^2, P (B, T) W, area (B,) m^2."""
    vn = v / 30.0
    return torch.stack([vn, a / 3.0, p / P_SCALE_W, vn * a, vn**3, (p > 0).to(v.dtype),
                        (area / 2.5)[:, None].expand_as(v)], dim=1)


class ParamOperator(nn.Module):
    """FNO: drive window -> unit coordinates z of the six parameters, shape (B, 6)."""

    def __init__(self, cfg: OperatorConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or OperatorConfig()
        w = self.cfg.width
        self.lift = nn.Conv1d(C_IN, w, 1)
        self.blocks = nn.ModuleList(FNOBlock(w, self.cfg.modes) for _ in range(self.cfg.n_layers))
        self.head = nn.Sequential(nn.Linear(2 * w, self.cfg.hidden), nn.GELU(), nn.Linear(self.cfg.hidden, 6))

    def forward(self, v, a, p, area, mask=None) -> torch.Tensor:
        """v, a, p, mask: (B, T); area (B,). Returns z in (0, 1), shape (B, 6)."""
        x = self.lift(window_features(v, a, p, area))
        for blk in self.blocks:
            x = blk(x)
        m = torch.ones_like(v) if mask is None else mask
        msum = m.sum(-1, keepdim=True).clamp(min=1.0)
        mean = (x * m[:, None]).sum(-1) / msum
        # power-weighted pooling: lets the head form regression-like statistics against P
        pw = (x * (p / P_SCALE_W * m)[:, None]).sum(-1) / msum
        return torch.sigmoid(self.head(torch.cat([mean, pw], dim=-1)))

    def n_params(self) -> int:
        return sum(q.numel() for q in self.parameters())
