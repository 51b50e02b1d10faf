"""Small shared helpers for the tests (not fixtures)."""

from __future__ import annotations

import numpy as np


def stress_codes(n: int = 3000, seed: int = 1) -> np.ndarray:
    """Random walks, full-scale jumps and holds at the rails: (n, 2) int32 ADC codes."""
    rs = np.random.default_rng(seed)
    codes = np.cumsum(rs.integers(-3, 4, size=(n, 2)), axis=0)
    q = n // 10
    codes[3 * q: 4 * q] = 32767
    codes[4 * q: 5 * q, 0] = -32768
    codes[5 * q: 5 * q + 50] = rs.integers(-32768, 32768, size=(50, 2))
    return np.clip(codes, -32768, 32767).astype(np.int32)
