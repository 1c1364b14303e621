"""What the paper's two plate flows share: the run checks of §4 and their probe layers."""
from __future__ import annotations

import numpy as np

from ..scheme import _in_range
from .base import check_divides


def check_plate_run(params):
    """The inclination and the lattice: 0 < angle < 90, spacing divides L (>= 4 layers) and
    periodic_length (>= 1)."""
    _in_range("angle", params.angle, 0.0, 90.0)
    check_divides(params.spacing, "L", params.L, 4)
    check_divides(params.spacing, "periodic_length", params.periodic_length, 1)


def centre_layer(y_nom, L):
    """Index of the layer nearest L/2 (the channel's centreline)."""
    return int(np.argmin(np.abs(y_nom - L / 2.0)))


def top_layer(y_nom, L):
    """Index of the top layer (the film's surface)."""
    return int(np.argmax(y_nom))
