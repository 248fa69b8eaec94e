"""Angle helpers."""

from __future__ import annotations

import numpy as np


def wrap_angle(a):
    """Wrap angles to [-pi, pi). Works elementwise on arrays."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
