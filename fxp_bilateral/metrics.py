"""Per-scenario metrics (docs/reference.md) from the kernels' accumulators and traces."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .engines.sim import Arithmetic, RunResult


def scenario_metrics(r: RunResult) -> dict[str, Any]:
    """The JSON metrics of one run: keys as the CLI documents them (SI-scaled units)."""
    s, n = r.stats, r.steps
    nc = s["n_contact"]
    out: dict[str, Any] = {
        "pos_err_rms_um": 1e6 * math.sqrt(s["sum_e2"] / n),
        "pos_err_max_um": 1e6 * s["max_e"],
        "force_err_rms_mN": 1e3 * math.sqrt(s["sum_ef2"] / n),
        "force_err_max_mN": 1e3 * s["max_ef"],
        "force_err_contact_rms_mN": 1e3 * math.sqrt(s["sum_efc2"] / nc) if nc else 0.0,
        "force_err_contact_max_mN": 1e3 * s["max_efc"],
        "contact_steps": int(nc),
        "peak_fh_N": s["peak_fh"],
        "peak_fe_N": s["peak_fe"],
        "peak_fm_N": s["peak_fm"],
        "peak_fs_N": s["peak_fs"],
        "saturated_steps": int(s["sat_steps"]),
        "adc_saturated_steps": int(s["adc_sat_steps"]),
        "steps": n,
        "duration_s": round(n * r.run.params.controller.Ts, 9),
    }
    if r.run.model.arithmetic is Arithmetic.FIXED:
        out["overflow_count"] = r.overflow_total
    return out


#: per-axis metrics that add up over the axes of a scenario (every other figure takes its
#: worst axis)
SUMMED_OVER_AXES = ("overflow_count",)


def worst_axis(axes: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One scenario's metrics over its axes (``[axes] n`` > 1): each figure the maximum over
    the axes (the worst axis for that figure), overflow counts summed (every overflow
    counts, as over scenarios), ``overflow_by_node`` summed node by node."""
    out: dict[str, Any] = {}
    for k, v in axes[0].items():
        vals = [m[k] for m in axes]
        if k == "overflow_by_node":
            merged: dict[str, int] = {}
            for d in vals:
                for node, c in d.items():
                    merged[node] = merged.get(node, 0) + c
            out[k] = merged
        elif k in SUMMED_OVER_AXES:
            out[k] = sum(vals)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[k] = max(vals)
        else:
            out[k] = v
    return out
