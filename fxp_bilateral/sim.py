"""Closed-loop simulation of the teleoperator under the controller (SPEC §4), batched.

A batch is any list of runs — scenarios × parameter sets × designs. Runs that share a graph
structure and an engine go to one call of a compiled kernel (:mod:`fxp_bilateral.kernels`),
which loops over the steps inside and over the runs with ``prange``; per-step interpreter
overhead is gone (SPEC §10).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .controller import build_graph
from .graph import Graph
from .kernels import load_kernels, graph_signature
from .params import Params, Scenario

#: layout of the per-run metric accumulators S[b, :] written by the kernels
STAT_FIELDS = ("sum_e2", "max_e", "sum_ef2", "max_ef", "sum_efc2", "n_contact", "peak_fh",
               "peak_fe", "peak_fm", "peak_fs", "sat_steps", "max_efc")


#: columns of the physical trace: positions [m], hand and wall forces [N], velocities [m/s],
#: sampled at t_k (before the step's forces act)
PHYS_FIELDS = ("x_m", "x_s", "f_h", "f_e", "v_m", "v_s")


class ControllerModel(Protocol):
    """What the kernels need from a controller implementation (float or a fixed design)."""

    graph: Graph

    @property
    def dialect(self) -> str: ...  # "float" or "fixed"

    @property
    def exact_int64(self) -> bool: ...  # fixed: all intermediates fit int64

    def const_row(self) -> np.ndarray: ...  # constants, graph order

    def type_table(self) -> np.ndarray: ...  # (n_quantized, 7) per-node parameters


@dataclass(frozen=True)
class FloatController:
    """The float64 reference: exact constants, float DAC model (SPEC §2, §4)."""

    graph: Graph

    @classmethod
    def from_params(cls, p: Params) -> FloatController:
        return cls(build_graph(p))

    @property
    def dialect(self) -> str:
        return "float"

    @property
    def exact_int64(self) -> bool:
        return True

    def const_row(self) -> np.ndarray:
        return np.array([n.value for n in self.graph.consts], dtype=np.float64)

    def type_table(self) -> np.ndarray:
        return np.zeros((len(self.graph.quantized), 7), dtype=np.int64)


@dataclass(frozen=True)
class Run:
    """One closed-loop run: parameters, scenario and controller implementation."""

    params: Params
    scenario: Scenario
    model: ControllerModel


@dataclass
class RunResult:
    """Metrics, traces and overflow/range records of one run."""

    run: Run
    steps: int
    stats: dict[str, float]
    codes: np.ndarray | None = None  #: (N, 2) ADC codes x_m, x_s
    dac: np.ndarray | None = None  #: (N, 2) DAC codes f_m, f_s
    phys: np.ndarray | None = None  #: (N, 6) PHYS_FIELDS at t_k
    overflow_counts: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    overflow_first: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    ranges: np.ndarray | None = None  #: (n_nodes, 2) min/max of every node (raw for fixed)

    @property
    def name(self) -> str:
        return self.run.scenario.name

    @property
    def overflow_total(self) -> int:
        return int(self.overflow_counts.sum())


def trajectory_segments(sc: Scenario) -> np.ndarray:
    """(S, 4) rows t0, T, x0, x1 of the minimum-jerk chain; "hold" keeps the last point."""
    rows = []
    t0, x = 0.0, 0.0
    for d, tgt in sc.trajectory:
        x1 = x if tgt is None else tgt
        rows.append((t0, d, x, x1))
        t0 += d
        x = x1
    return np.array(rows, dtype=np.float64)


def plant_row(p: Params, sc: Scenario) -> np.ndarray:
    half = 2 ** (p.sensors.adc_bits - 1)
    return np.array([
        p.plant.m_m, p.plant.m_s, sc.K_h, sc.B_h,
        0.0 if sc.x_w is None else sc.x_w, sc.K_e, sc.B_e, 0.0 if sc.x_w is None else 1.0,
        p.LSB_x, p.LSB_f, sc.noise_lsb, float(p.controller.delay_steps),
        float(-half), float(half - 1), p.controller.Ts], dtype=np.float64)


def scenario_noise(sc: Scenario, n: int) -> np.ndarray:
    """Standard normals from Generator(PCG64(seed)), master then slave each step (SPEC §4)."""
    rng = np.random.Generator(np.random.PCG64(sc.seed))
    return rng.standard_normal(size=(n, 2))


def simulate(runs: Sequence[Run], record: bool = True, nsub: int = 2,
             track_ranges: bool = False) -> list[RunResult]:
    """Run every closed loop; groups of the same graph structure and engine share one call."""
    results: list[RunResult | None] = [None] * len(runs)
    groups: dict[tuple[str, str, bool], list[int]] = {}
    for i, r in enumerate(runs):
        key = (graph_signature(r.model.graph), r.model.dialect, r.model.exact_int64)
        groups.setdefault(key, []).append(i)
    for (_, dialect, exact64), idx in groups.items():
        part = _simulate_group([runs[i] for i in idx], dialect, exact64, record, nsub,
                               track_ranges)
        for i, res in zip(idx, part, strict=True):
            results[i] = res
    return [r for r in results if r is not None]


def _simulate_group(runs: list[Run], dialect: str, exact64: bool, record: bool, nsub: int,
                    track_ranges: bool) -> list[RunResult]:
    graph = runs[0].model.graph
    mod = load_kernels(graph, dialect, compiled=exact64)
    B = len(runs)
    steps = np.array([r.scenario.steps(r.params.controller.Ts) for r in runs], dtype=np.int64)
    nmax = int(steps.max())
    segs = [trajectory_segments(r.scenario) for r in runs]
    smax = max(len(s) for s in segs)
    SEG = np.zeros((B, smax, 4))
    for b, s in enumerate(segs):
        SEG[b, : len(s)] = s
    NSEG = np.array([len(s) for s in segs], dtype=np.int64)
    P = np.stack([plant_row(r.params, r.scenario) for r in runs])
    noisy = [b for b, r in enumerate(runs) if r.scenario.noise_lsb > 0]
    NOISE = np.zeros((B, nmax if noisy else 1, 2))
    for b in noisy:
        NOISE[b, : steps[b]] = scenario_noise(runs[b].scenario, int(steps[b]))
    cdtype = np.float64 if dialect == "float" else (np.int64 if exact64 else object)
    C = np.stack([r.model.const_row() for r in runs]).astype(cdtype)
    T = np.stack([r.model.type_table() for r in runs])
    if not exact64:
        T = T.astype(object)
    n = nmax if record else 0
    OUT_CODE = np.zeros((B, n, 2), dtype=np.int32)
    OUT_DAC = np.zeros((B, n, 2), dtype=np.int32)
    OUT_PHYS = np.zeros((B, n, len(PHYS_FIELDS)), dtype=np.float64)
    S = np.zeros((B, len(STAT_FIELDS)))
    nq, nn = len(graph.quantized), len(graph)
    OC = np.zeros((B, nq), dtype=np.int64)
    OF = np.full((B, nq), -1, dtype=np.int64)
    rdtype = np.float64 if dialect == "float" else (np.int64 if exact64 else object)
    R = np.zeros((B, nn, 2), dtype=rdtype)
    if dialect == "float":
        R[:, :, 0], R[:, :, 1] = np.inf, -np.inf
    elif exact64:
        R[:, :, 0], R[:, :, 1] = np.iinfo(np.int64).max, np.iinfo(np.int64).min
    else:
        R[:, :, 0], R[:, :, 1] = 2**200, -(2**200)
    fn = mod.closed_loop_ranges if track_ranges else mod.closed_loop
    fn(C, T, P, SEG, NSEG, NOISE, steps, nsub, record, OUT_CODE, OUT_DAC, OUT_PHYS, S, OC, OF, R)
    out = []
    for b, r in enumerate(runs):
        nb = int(steps[b])
        out.append(RunResult(
            run=r, steps=nb, stats=dict(zip(STAT_FIELDS, map(float, S[b]), strict=True)),
            codes=OUT_CODE[b, :nb].copy() if record else None,
            dac=OUT_DAC[b, :nb].copy() if record else None,
            phys=OUT_PHYS[b, :nb].copy() if record else None,
            overflow_counts=OC[b].copy(), overflow_first=OF[b].copy(),
            ranges=R[b].copy() if track_ranges else None))
    return out


def open_loop(model: ControllerModel, codes: Sequence[np.ndarray], track_ranges: bool = False
              ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray | None]:
    """Run the controller alone on recorded ADC codes: one (N, 2) array per run.

    Returns the DAC codes per run, overflow counts (B, nq), first overflow steps (B, nq) and
    (optionally) node ranges (B, n_nodes, 2).
    """
    graph = model.graph
    mod = load_kernels(graph, model.dialect, compiled=model.exact_int64)
    B = len(codes)
    steps = np.array([len(c) for c in codes], dtype=np.int64)
    nmax = int(steps.max()) if B else 0
    CODES = np.zeros((B, nmax, 2), dtype=np.int32)
    for b, c in enumerate(codes):
        CODES[b, : len(c)] = c
    exact64 = model.exact_int64
    cdtype = np.float64 if model.dialect == "float" else (np.int64 if exact64 else object)
    C = np.tile(model.const_row().astype(cdtype), (B, 1))
    T = np.tile(model.type_table(), (B, 1, 1))
    if not exact64:
        T = T.astype(object)
    OUT = np.zeros((B, nmax, 2), dtype=np.int32)
    nq, nn = len(graph.quantized), len(graph)
    OC = np.zeros((B, nq), dtype=np.int64)
    OF = np.full((B, nq), -1, dtype=np.int64)
    R = np.zeros((B, nn, 2), dtype=np.float64 if model.dialect == "float" else
                 (np.int64 if exact64 else object))
    if model.dialect == "float":
        R[:, :, 0], R[:, :, 1] = np.inf, -np.inf
    elif exact64:
        R[:, :, 0], R[:, :, 1] = np.iinfo(np.int64).max, np.iinfo(np.int64).min
    else:
        R[:, :, 0], R[:, :, 1] = 2**200, -(2**200)
    fn = mod.open_loop_ranges if track_ranges else mod.open_loop
    fn(C, T, CODES, steps, OUT, OC, OF, R)
    return ([OUT[b, : steps[b]].copy() for b in range(B)], OC, OF,
            R if track_ranges else None)
