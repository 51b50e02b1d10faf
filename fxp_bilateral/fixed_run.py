"""The fixed-point engine in closed loop and its comparison with the float reference (SPEC §4).

* closed loop: the plant in float, the controller bit-accurate; against the float closed loop
  of the same scenario the **positions** are compared (max |Δ ADC code|);
* open loop: the float controller is fed the fixed run's ADC codes and its DAC codes are
  compared with the fixed run's (closed-loop force maxima say nothing about quantization).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .api import SimulationReport, run_float
from .config import Config
from .controller import build_graph
from .design import Design, resolve_design
from .graph import Op
from .metrics import code_diff_max, code_diff_rms
from .params import Scenario
from .sim import FloatController, Run, RunResult, open_loop, simulate


def float_ranges(cfg: Config) -> dict[str, tuple[float, float]]:
    """Min/max of every node over all scenarios of ``cfg``, float closed loop (SPEC §8)."""
    res = run_float(cfg, list(cfg.params.scenarios), record=False, track_ranges=True)
    graph = build_graph(cfg.params)
    out: dict[str, tuple[float, float]] = {}
    for i, n in enumerate(graph):
        lo = min(float(r.ranges[i, 0]) for r in res if r.ranges is not None)
        hi = max(float(r.ranges[i, 1]) for r in res if r.ranges is not None)
        out[n.name] = (lo, hi)
    return out


def design_for(cfg: Config, name: str = "design") -> Design:
    """The design a config describes (derived IWLs use the float ranges of its scenarios)."""
    graph = build_graph(cfg.params)
    memo: dict[str, dict[str, tuple[float, float]]] = {}

    def provider() -> Mapping[str, tuple[float, float]]:
        if "r" not in memo:
            memo["r"] = float_ranges(cfg)
        return memo["r"]

    return resolve_design(graph, cfg.types, cfg.source, float_ranges=provider, name=name)


def fixed_ranges(design: Design, results: Sequence[RunResult]) -> dict[str, tuple[float, float]]:
    """Real-valued min/max of every node over fixed runs (raw ranges scaled by the types)."""
    out: dict[str, tuple[float, float]] = {}
    for i, n in enumerate(design.graph):
        if n.op is Op.CONST:
            v = float(design.const_raw[n.name] * design.fx(n.name).lsb)
            out[n.name] = (v, v)
            continue
        lsb = float(design.fx(n.name).lsb)
        lo = min(int(r.ranges[i, 0]) for r in results if r.ranges is not None)
        hi = max(int(r.ranges[i, 1]) for r in results if r.ranges is not None)
        out[n.name] = (lo * lsb, hi * lsb)
    return out


def run_fixed(cfg: Config, design: Design, scenarios: Sequence[Scenario], record: bool = True,
              track_ranges: bool = False) -> list[RunResult]:
    return simulate([Run(cfg.params, s, design) for s in scenarios], record=record,
                    track_ranges=track_ranges)


def compare_with_float(cfg: Config, fixed: Sequence[RunResult], ref: Sequence[RunResult]
                       ) -> dict[str, dict[str, Any]]:
    """Per scenario: closed-loop position and open-loop force differences (SPEC §4)."""
    fmodel = FloatController.from_params(cfg.params)
    codes = [r.codes for r in fixed]
    assert all(c is not None for c in codes)
    dac_float, _, _, _ = open_loop(fmodel, codes)  # type: ignore[arg-type]
    out: dict[str, dict[str, Any]] = {}
    for fx, fl, df in zip(fixed, ref, dac_float, strict=True):
        assert fx.codes is not None and fl.codes is not None and fx.dac is not None
        out[fx.name] = {
            "pos_diff_max_lsb": code_diff_max(fx.codes, fl.codes),
            "pos_diff_rms_lsb": round(code_diff_rms(fx.codes, fl.codes), 6),
            "fm_diff_max_lsb": code_diff_max(fx.dac[:, 0], df[:, 0]),
            "fs_diff_max_lsb": code_diff_max(fx.dac[:, 1], df[:, 1]),
            "fm_diff_rms_lsb": round(code_diff_rms(fx.dac[:, 0], df[:, 0]), 6),
            "fs_diff_rms_lsb": round(code_diff_rms(fx.dac[:, 1], df[:, 1]), 6),
            "overflow_by_node": overflow_by_node(fx),
        }
    return out


def overflow_by_node(r: RunResult) -> dict[str, int]:
    g = r.run.model.graph
    return {n.name: int(c) for n, c in zip(g.quantized, r.overflow_counts, strict=True) if c}


def fixed_report(cfg: Config, scenarios: Sequence[Scenario], design: Design | None = None,
                 reference: Sequence[RunResult] | None = None) -> SimulationReport:
    """Fixed closed loops compared with float ones (``reference``: float runs of the same
    scenarios, recorded, if the caller has them already)."""
    d = design or design_for(cfg)
    fixed = run_fixed(cfg, d, scenarios)
    ref = list(reference) if reference is not None else run_float(cfg, scenarios)
    return SimulationReport("fixed", fixed, reference=ref,
                            extra=compare_with_float(cfg, fixed, ref))


def total_overflows(results: Sequence[RunResult]) -> int:
    return int(sum(np.sum(r.overflow_counts) for r in results))
