"""The fixed-point runs against the float reference, and node ranges of runs.

* closed loop: the plant in float, the controller bit-accurate; against the float closed loop
  of the same scenario the **positions** are compared (max |Δ ADC code|);
* open loop: the float controller is fed the fixed run's ADC codes and its DAC codes are
  compared with the fixed run's (closed-loop force maxima say nothing about quantization: one
  ADC code flipping gives a one-step force spike of 15–30 DAC LSB even between two float
  runs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..fixedpoint.design import Design
from ..model.graph import Graph, Op
from .sim import FloatController, RunResult, open_loop


def node_ranges(graph: Graph, results: Sequence[RunResult], design: Design | None = None
                ) -> dict[str, tuple[float, float]]:
    """Min/max of every node over runs with ranges tracked: real values (float runs), or
    raw ranges scaled by the design's types (fixed runs)."""
    out: dict[str, tuple[float, float]] = {}
    for i, n in enumerate(graph):
        if n.op is Op.TABLE:  # its entries, as the design quantizes them (or exact)
            assert n.table is not None
            vals = ([float(r * design.fx(n.name).lsb) for r in design.table_raw[n.name]]
                    if design is not None else list(n.table))
            out[n.name] = (min(vals), max(vals))
            continue
        if design is not None and n.op is Op.CONST:
            v = float(design.const_raw[n.name] * design.fx(n.name).lsb)
            out[n.name] = (v, v)
            continue
        if design is not None and graph.is_boolean(n.name):
            out[n.name] = (0.0, 1.0)  # a Boolean has no type: false and true
            continue
        lo = min(r.ranges[i, 0] for r in results if r.ranges is not None)
        hi = max(r.ranges[i, 1] for r in results if r.ranges is not None)
        if design is None:
            out[n.name] = (float(lo), float(hi))
        else:
            lsb = float(design.fx(n.name).lsb)
            out[n.name] = (int(lo) * lsb, int(hi) * lsb)
    return out


def compare_with_float(float_model: FloatController, fixed: Sequence[RunResult],
                       ref: Sequence[RunResult],
                       bounds: tuple[float, float] = (math.inf, math.inf)
                       ) -> dict[tuple[str, int], dict[str, Any]]:
    """Per run (scenario name, axis): closed-loop position and open-loop force differences
    against the float run of the same key, and the steps beyond ``bounds`` (position ADC
    LSB, force DAC LSB: a step counts when either motor's difference exceeds it)."""
    codes = [r.codes for r in fixed]
    assert all(c is not None for c in codes)
    dac_float, _, _, _ = open_loop(float_model, codes,  # type: ignore[arg-type]
                                    axes=[r.axis for r in fixed])
    out: dict[tuple[str, int], dict[str, Any]] = {}
    for fx, fl, df in zip(fixed, ref, dac_float, strict=True):
        assert fx.codes is not None and fl.codes is not None and fx.dac is not None
        assert fx.key == fl.key
        out[fx.key] = {
            "pos_diff_max_lsb": code_diff_max(fx.codes, fl.codes),
            "pos_diff_rms_lsb": round(code_diff_rms(fx.codes, fl.codes), 6),
            "fm_diff_max_lsb": code_diff_max(fx.dac[:, 0], df[:, 0]),
            "fs_diff_max_lsb": code_diff_max(fx.dac[:, 1], df[:, 1]),
            "fm_diff_rms_lsb": round(code_diff_rms(fx.dac[:, 0], df[:, 0]), 6),
            "fs_diff_rms_lsb": round(code_diff_rms(fx.dac[:, 1], df[:, 1]), 6),
            "overflow_by_node": overflow_by_node(fx),
            "pos_beyond_steps": steps_beyond(fx.codes, fl.codes, bounds[0]),
            "force_beyond_steps": steps_beyond(fx.dac, df, bounds[1]),
        }
    return out


def overflow_by_node(r: RunResult) -> dict[str, int]:
    g = r.run.model.graph
    return {n.name: int(c) for n, c in zip(g.quantized, r.overflow_counts, strict=True) if c}


def total_overflows(results: Sequence[RunResult]) -> int:
    return int(sum(np.sum(r.overflow_counts) for r in results))


def code_diff_max(a: np.ndarray, b: np.ndarray) -> int:
    """Max |a − b| over two integer code traces of the same length (LSB)."""
    if a.shape != b.shape:
        raise ValueError("traces of different lengths")
    return int(np.max(np.abs(a.astype(np.int64) - b.astype(np.int64)))) if a.size else 0


def steps_beyond(a: np.ndarray, b: np.ndarray, bound: float) -> int:
    """Steps (rows) of two (N, 2) code traces in which either column differs by more than
    ``bound``."""
    d = np.abs(a.astype(np.int64) - b.astype(np.int64))
    return int(np.count_nonzero(d.max(axis=1) > bound)) if d.size else 0


def code_diff_rms(a: np.ndarray, b: np.ndarray) -> float:
    d = a.astype(np.float64) - b.astype(np.float64)
    return float(np.sqrt(np.mean(d * d))) if d.size else 0.0
