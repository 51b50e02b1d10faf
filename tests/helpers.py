"""Small shared helpers for the tests (not fixtures)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.vectors import render, sets_from_runs, write_vectors


def stress_codes(n: int = 3000, seed: int = 1) -> np.ndarray:
    """Random walks, full-scale jumps and holds at the rails: (n, 2) int32 ADC codes."""
    rs = np.random.default_rng(seed)
    codes = np.cumsum(rs.integers(-3, 4, size=(n, 2)), axis=0)
    q = n // 10
    codes[3 * q: 4 * q] = 32767
    codes[4 * q: 5 * q, 0] = -32768
    codes[5 * q: 5 * q + 50] = rs.integers(-32768, 32768, size=(50, 2))
    return np.clip(codes, -32768, 32767).astype(np.int32)


#: a narrow design whose truncate/wrap/half-up nodes overflow on the stress set
NARROW: dict[str, Any] = {
    "default": {"wl": 14, "const_wl": 12, "round": "truncate", "overflow": "wrap",
                "margin_bits": 0},
    "groups": {"observer": {"wl": 20, "round": "half-up"}},
    "nodes": {"u_c": {"type": "<±10,-2>", "overflow": "saturate"},
              "dac_s": {"round": "half-up"}}}

#: a design with exact intermediates wider than 64 bits (79)
WIDE: dict[str, Any] = {"default": {"wl": 40, "const_wl": 40},
                        "nodes": {"u_c": {"wl": 16, "overflow": "wrap"}}}


def write_stress_vectors(pipe: Pipeline, out: Path) -> None:
    """The stress set alone (open loop) as a vector folder of the pipeline's design."""
    d = pipe.design
    write_vectors(out, render(pipe.cfg, d, pipe.float_model,
                              sets_from_runs(pipe.cfg, d, [], stress=True)))
