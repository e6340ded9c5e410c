"""What every reader of a source file shares, below :mod:`vega_core.data.sources` and
:mod:`vega_core.data.packaged` (which both need it, and one imports the other): the error a missing or corrupt
source raises, and the sha256 of a file."""

from __future__ import annotations

import hashlib
from pathlib import Path


class SourceError(ValueError):
    """A source file is missing, cannot be fetched, or fails its size/checksum."""


def sha256_file(path: str | Path, chunk: int = 1 << 20) -> str:
    """sha256 (hex) of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while b := f.read(chunk):
            h.update(b)
    return h.hexdigest()
