"""Checks of the values a browser tab sends (click rays, numbers) before the explorer uses them: a bad value
raises ``ValueError`` saying what is wrong, so the tab can report it and keep its trip."""

from __future__ import annotations

import math

import numpy as np


def check_number(value, lo: float, hi: float, what: str) -> float:
    """``value`` as a finite float in ``[lo, hi]``; ValueError (saying what is wrong) otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{what}: {v} is not a finite number")
    if not lo <= v <= hi:
        raise ValueError(f"{what}: {v:g} is outside [{lo:g}, {hi:g}]")
    return v


def check_vector(value, what: str, n: int = 3) -> np.ndarray:
    """``value`` as a finite float vector of length ``n``; ValueError otherwise."""
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: {value!r} is not a vector of {n} numbers") from None
    if v.shape != (n,):
        raise ValueError(f"{what}: expected {n} numbers, got {v.size}")
    if not np.all(np.isfinite(v)) or np.abs(v).max() > 1e9:
        raise ValueError(f"{what}: {v.tolist()} has a non-finite or huge component")
    return v


def without_title(msg: str, title: str) -> str:
    """A message without its leading ``"title: "`` (the notification shows the title already)."""
    return msg[len(title) + 2:] if msg.startswith(title + ": ") else msg


__all__ = ["check_number", "check_vector", "without_title"]
