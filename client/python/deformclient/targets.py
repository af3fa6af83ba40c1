"""Group targets: Affine matrices (a group's targets are R * rest + t)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

__all__ = ["Affine", "affine", "translation"]


@dataclass(frozen=True)
class Affine:
    """A group target as a row-major 3x4 affine matrix [R | t] (12 numbers): the group's
    targets are R * rest + t."""

    m: Tuple[float, ...]


def affine(matrix) -> Affine:
    """An Affine from 12 numbers (row-major 3x4), a 3x4 or a 4x4 matrix (last row dropped)."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape == (4, 4):
        m = m[:3]
    m = m.ravel()
    if m.size != 12:
        raise ValueError(f"an affine target needs 12 numbers (3x4), got {m.size}")
    return Affine(tuple(float(v) for v in m))


def translation(dx: float, dy: float, dz: float) -> Affine:
    """The Affine target that translates a group's rest positions by (dx, dy, dz)."""
    return Affine((1.0, 0.0, 0.0, float(dx), 0.0, 1.0, 0.0, float(dy), 0.0, 0.0, 1.0, float(dz)))
