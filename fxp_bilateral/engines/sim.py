"""Closed-loop simulation of the teleoperator under the controller, batched.

A batch is any list of runs — scenarios × parameter sets × designs. Runs that share a graph
structure and an engine go to one call of a compiled kernel (:mod:`fxp_bilateral.engines.vm`),
which loops over the steps inside; the batch is split over threads (the kernels release the
GIL). Per-step interpreter overhead is gone.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..fixedpoint.design import Design
from ..model.graph import Graph, Op
from ..netlist.netlist import Netlist
from ..params import Arm, Params, Scenario
from . import physics, vm
from .kernel import kernel, kernel_kind, wide_kernel, wide_pays, wide_rows
from .models import Arithmetic, FixedController, FloatController, Model, as_model
from .program import Lowered, Program

__all__ = ["Arithmetic", "FixedController", "FloatController", "Model", "Run", "RunResult",
           "axis_runs", "simulate",
           "simulate_vs_float", "open_loop", "open_loop_batch", "on_axes", "STAT_FIELDS",
           "PHYS_FIELDS"]

#: names of the per-run metric accumulators S[b, :] written by the kernels
STAT_FIELDS = tuple(f.name.lower() for f in physics.St)


#: columns of the physical trace: positions [m], hand and wall forces [N], velocities [m/s],
#: sampled at t_k (before the step's forces act)
PHYS_FIELDS = ("x_m", "x_s", "f_h", "f_e", "v_m", "v_s")


@dataclass(frozen=True)
class Run:
    """One closed-loop run: parameters, scenario and controller implementation (a design
    stands for its bit-accurate model), on axis ``axis`` (its per-axis constants)."""

    params: Params
    scenario: Scenario
    model: Model
    axis: int = 0  #: which axis pair of an ``[axes] n`` > 1 device this run is (0-based)
    #: the planar2 arm this run is joint ``axis`` of (None: an independent axis); the
    #: engines step a device's two joints together, runs (joint 0, joint 1) adjacent
    arm: Arm | None = None

    def __init__(self, params: Params, scenario: Scenario, model: Model | Design,
                 axis: int = 0, arm: Arm | None = None) -> None:
        object.__setattr__(self, "params", params)
        object.__setattr__(self, "scenario", scenario)
        # axis k runs its per-axis constants (the model's values there)
        object.__setattr__(self, "model", as_model(model).at_axis(axis))
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "arm", arm)

    @property
    def key(self) -> tuple[str, int]:
        """(scenario name, axis): what a run is the reference or the figures of."""
        return (self.scenario.name, self.axis)


def axis_runs(params: Params, scenario: Scenario, model: Model | Design) -> list[Run]:
    """The runs of a scenario on every axis pair of the device (``[axes] n``): axis k runs
    the single-axis parameters :meth:`Params.axis` and scenario :meth:`Scenario.axis` of k
    under the same controller model (one graph on every axis). Independent axes are
    independent runs; the engines batch them like designs. The joints of a planar2 arm
    are runs that carry the arm and step together (the engines keep each pair adjacent).
    One axis: ``[Run(params, scenario, model)]``."""
    n = params.axes.n
    if n == 1:
        return [Run(params, scenario, model)]
    arm = params.axes.arm if params.axes.plant == "planar2" else None
    return [Run(params.axis(k), scenario.axis(k), model, k, arm) for k in range(n)]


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
    def axis(self) -> int:
        return self.run.axis

    @property
    def key(self) -> tuple[str, int]:
        return self.run.key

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


def plant_row(p: Params, sc: Scenario, arm: Arm | None = None) -> np.ndarray:
    half = 2 ** (p.sensors.adc_bits - 1)
    row = np.zeros(physics.N_PLANT)
    Pl = physics.Pl
    row[Pl.M_M], row[Pl.M_S], row[Pl.K_H], row[Pl.B_H] = p.plant.m_m, p.plant.m_s, sc.K_h, sc.B_h
    row[Pl.X_W] = 0.0 if sc.x_w is None else sc.x_w
    row[Pl.K_E], row[Pl.B_E] = sc.K_e, sc.B_e
    row[Pl.HAS_WALL] = 0.0 if sc.x_w is None else 1.0
    row[Pl.LSB_X], row[Pl.LSB_F], row[Pl.NOISE] = p.LSB_x, p.LSB_f, sc.noise_lsb
    row[Pl.DELAY] = float(p.controller.delay_steps)
    row[Pl.ADC_LO], row[Pl.ADC_HI], row[Pl.TS] = -half, half - 1, p.controller.Ts
    row[Pl.F_C] = p.plant.f_coulomb
    if arm is not None:
        row[Pl.L1], row[Pl.L2], row[Pl.M1], row[Pl.M2] = arm.l1, arm.l2, arm.m1, arm.m2
        row[Pl.Q1], row[Pl.Q2] = arm.q1, arm.q2
        # the home point once per run, not in every sub-step (the engine's own kinematics)
        row[Pl.X0], row[Pl.Y0] = physics._arm_kin(row[None, :], 0, arm.q1, arm.q2)[:2]
    return row


def scenario_noise(sc: Scenario, n: int) -> np.ndarray:
    """Standard normals from Generator(PCG64(seed)), master then slave each step."""
    rng = np.random.Generator(np.random.PCG64(sc.seed))
    return rng.standard_normal(size=(n, 2))


def _threads(B: int) -> int:
    return max(1, min(os.cpu_count() or 1, B, 16))


def _engine(model: Model) -> tuple[Any, bool]:
    """The vm module to run a model on: compiled (int64/float64) or pure Python (exact)."""
    if model.exact_int64:
        return vm, True
    return vm.pure(), False


def _wide(models: Sequence[Model], steps: int | None) -> Netlist | None:
    """The netlist of a batch of ``steps`` controller steps in all that runs on a compiled
    double-word design kernel (:func:`.kernel.wide_kernel`): one fixed-point design whose
    intermediates exceed 62 bits but whose words fit int64, under ``FXPB_KERNEL`` auto (when
    it pays: :func:`.kernel.wide_pays`; ``steps`` None: not weighed) or design; else None."""
    m0 = models[0]
    if (not isinstance(m0, FixedController) or m0.exact_int64 or m0.netlist.per_axis
            or kernel_kind() not in ("auto", "design")
            or wide_rows(m0.netlist, m0.lowered) is None):
        return None
    h = m0.design.hash
    if not all(isinstance(m, FixedController) and m.design.hash == h for m in models):
        return None
    if steps is not None and not wide_pays(_program(m0.graph), m0.netlist, steps):
        return None
    return m0.netlist


def _wide_key(model: Model) -> str | None:
    """Batches are split by design where each design may get its own double-word kernel."""
    return (model.design.hash  # type: ignore[union-attr]
            if _wide([model], None) is not None else None)


def _compiled(eng: Any, prog: Program, ctl: vm.Ctl | None, steps: int = 0,
              low: Lowered | None = None) -> Any:
    """The engine of a batch of ``steps`` controller steps in all (``FXPB_KERNEL``,
    :mod:`.kernel`): the table interpreter, the graph's kernel or (one fixed-point design,
    ``ctl``) the design's — compiled, or on the exact Python-integer path (``eng`` is the
    pure module) as plain Python."""
    return kernel(prog, ctl, pure=eng is not vm, steps=steps, low=low)


def _lowered(models: Sequence[Model]) -> Lowered | None:
    """A fixed-point batch's program (its first design's: every design of a graph lowers to
    the same instructions, checked), None for the float reference."""
    m0 = models[0]
    if not isinstance(m0, FixedController):
        return None
    low = m0.lowered
    for m in models[1:]:
        assert isinstance(m, FixedController)
        if m.lowered.instructions is not low.instructions and not np.array_equal(
                m.lowered.instructions, low.instructions):
            raise ValueError("a batch's designs must lower to one program")
    return low


def _slots(models: Sequence[Model], prog: Program) -> int:
    """Value slots of a batch: the float program's or the fixed-point program's (the graph's
    nodes, then the temporaries and literals)."""
    low = _lowered(models)
    return prog.float.n_slots if low is None else low.n_slots


def _initial_values(models: Sequence[Model], prog: Program, exact64: bool,
                    arithmetic: Arithmetic) -> np.ndarray:
    """Every slot's value before the first step: the constants, a fixed-point program's
    literals, 0 elsewhere."""
    dtype = np.float64 if arithmetic is Arithmetic.FLOAT else (np.int64 if exact64 else object)
    V0 = np.zeros((len(models), _slots(models, prog)), dtype=dtype)
    if dtype is object:
        V0[:] = 0
    for b, m in enumerate(models):
        row = m.const_row()
        for slot, v in zip(prog.const_slots, row, strict=True):
            V0[b, slot] = v if dtype is not object else int(v)
        low = m.lowered if isinstance(m, FixedController) else prog.float
        for slot, lit in zip(low.lit_slots, low.lit_values, strict=True):
            V0[b, slot] = lit
    return V0


def _type_tables(models: Sequence[Model], exact64: bool) -> np.ndarray:
    T = np.stack([m.type_table() for m in models])
    if not exact64:
        T = T.astype(object)
        T[:] = np.vectorize(int, otypes=[object])(T)
    return T


def _range_init(B: int, n: int, arithmetic: Arithmetic, exact64: bool) -> np.ndarray:
    if arithmetic is Arithmetic.FLOAT:
        R = np.empty((B, n, 2))
        R[:, :, 0], R[:, :, 1] = np.inf, -np.inf
    elif exact64:
        R = np.empty((B, n, 2), dtype=np.int64)
        R[:, :, 0], R[:, :, 1] = np.iinfo(np.int64).max, np.iinfo(np.int64).min
    else:
        R = np.empty((B, n, 2), dtype=object)
        R[:, :, 0], R[:, :, 1] = 2**300, -(2**300)
    return R


def simulate(runs: Sequence[Run], record: bool = True, nsub: int = 2,
             track_ranges: bool = False) -> list[RunResult]:
    """Run every closed loop; runs of one graph structure and engine share one kernel call."""
    results: list[RunResult | None] = [None] * len(runs)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, r in enumerate(runs):
        key = (_signature(r.model.graph), r.model.arithmetic, r.model.exact_int64,
               _wide_key(r.model), r.arm is not None)
        groups.setdefault(key, []).append(i)
    for idx in groups.values():
        part = _simulate_group([runs[i] for i in idx], record, nsub, track_ranges)
        for i, res in zip(idx, part, strict=True):
            results[i] = res
    return [r for r in results if r is not None]


def _signature(graph: Graph) -> tuple[Any, ...]:
    return tuple((n.name, n.op, n.args, n.prime, n.io, None if n.table is None else
                  len(n.table)) for n in graph) + (graph.outputs,)


_programs: dict[tuple[Any, ...], Program] = {}


def _program(graph: Graph) -> Program:
    key = _signature(graph)
    if key not in _programs:
        _programs[key] = Program(graph)
    return _programs[key]


def _plant(runs: Sequence[Run]) -> physics.Plant:
    """The plant-side arrays of a batch of runs (parameters, trajectories, noise, steps)."""
    B = len(runs)
    steps = np.array([r.scenario.steps(r.params.controller.Ts) for r in runs], dtype=np.int64)
    nmax = int(steps.max())
    segs = [trajectory_segments(r.scenario) for r in runs]
    SEG = np.zeros((B, max(len(s) for s in segs), 4))
    for b, s in enumerate(segs):
        SEG[b, : len(s)] = s
    NSEG = np.array([len(s) for s in segs], dtype=np.int64)
    P = np.stack([plant_row(r.params, r.scenario, r.arm) for r in runs])
    noisy = [b for b, r in enumerate(runs) if r.scenario.noise_lsb > 0]
    NOISE = np.zeros((B, nmax if noisy else 1, 2))
    for b in noisy:
        NOISE[b, : steps[b]] = scenario_noise(runs[b].scenario, int(steps[b]))
    return physics.Plant(P, SEG, NSEG, NOISE, steps)


def _pairs(runs: Sequence[Run]) -> int:
    """The batch's unit of rows: 2 for planar2 joints (each device's joint 0 then joint 1,
    adjacent — checked), else 1."""
    if runs[0].arm is None:
        return 1
    ok = len(runs) % 2 == 0 and all(
        a.arm is not None and a.axis == 0 and b.axis == 1 and a.arm == b.arm
        and a.scenario.name == b.scenario.name
        for a, b in zip(runs[::2], runs[1::2], strict=True))
    if not ok:
        raise ValueError("planar2 runs must come as adjacent (joint 0, joint 1) pairs of one "
                         "scenario (engines.sim.axis_runs)")
    return 2


_NO_FIXED = np.zeros((0, vm.N_PINS), dtype=np.int64)


def _prog(prog: Program, models: Sequence[Model]) -> vm.Prog:
    """The kernels' program of a batch: the fixed-point instructions of its designs (none for
    the float reference), the graph's register updates, I/O slots and float instructions."""
    low = _lowered(models)
    return vm.Prog(_NO_FIXED if low is None else low.instructions, prog.updates, prog.io,
                   prog.instructions)


def _ctl(models: Sequence[Model], prog: Program, exact64: bool, wide: bool = False
         ) -> vm.Ctl:
    """The batch's controller arrays; ``wide``: a double-word kernel's (int64 values and
    entries, no per-cell table: every step is a literal of the kernel)."""
    arithmetic = models[0].arithmetic
    ROM = np.stack([m.rom_row() for m in models])
    if wide:
        T = np.zeros((len(models), *models[0].type_table().shape), dtype=np.int64)
        return vm.Ctl(_initial_values(models, prog, True, arithmetic), T, ROM.astype(np.int64))
    if not exact64:
        ROM = ROM.astype(object)
        ROM[:] = np.vectorize(int, otypes=[object])(ROM)
    return vm.Ctl(_initial_values(models, prog, exact64, arithmetic),
                  _type_tables(models, exact64), ROM)


def _acc(B: int, prog: Program, arithmetic: Arithmetic, exact64: bool, track: bool,
         last: bool = False, slots: int | None = None) -> vm.Acc:
    """Accumulators; ranges and last values over ``slots`` value slots (the graph's nodes by
    default: a fixed-point program's temporaries follow them)."""
    nq, nn = len(prog.graph.quantized), slots or len(prog.graph)
    dtype = np.float64 if arithmetic is Arithmetic.FLOAT else (np.int64 if exact64 else object)
    return vm.Acc(np.zeros((B, len(physics.St))), np.zeros((B, nq), dtype=np.int64),
                  np.zeros((B, nq), dtype=np.int64),
                  np.full((B, nq), -1, dtype=np.int64),
                  _range_init(B, nn if track else 1, arithmetic, exact64),
                  np.zeros((B, nn if last else 1), dtype=dtype))


def _simulate_group(runs: list[Run], record: bool, nsub: int, track_ranges: bool
                    ) -> list[RunResult]:
    model0 = runs[0].model
    arithmetic = model0.arithmetic
    prog = _program(model0.graph)
    eng, exact64 = _engine(model0)
    B = len(runs)
    plant = _plant(runs)
    steps = plant.NSTEPS
    wide = _wide([r.model for r in runs], int(steps.sum()))
    exact64 = exact64 or wide is not None
    n = int(steps.max()) if record else 0
    trace = physics.Trace(np.zeros((B, n, 2), dtype=np.int32), np.zeros((B, n, 2), dtype=np.int32),
                     np.zeros((B, n, len(PHYS_FIELDS)), dtype=np.float64))
    models = [r.model for r in runs]
    acc = _acc(B, prog, arithmetic, exact64, track_ranges, slots=_slots(models, prog))
    ctl = _ctl(models, prog, exact64, wide is not None)
    eng = (wide_kernel(prog, wide) if wide is not None
           else _compiled(eng, prog, None if arithmetic is Arithmetic.FLOAT else ctl,
                          int(steps.sum()), _lowered(models)))
    unit = _pairs(runs)
    fn = (eng.closed_loop_float if arithmetic is Arithmetic.FLOAT else eng.closed_loop_fixed,
          eng.closed_loop_float_arm if arithmetic is Arithmetic.FLOAT else eng.closed_loop_fixed_arm
          )[unit - 1]
    head = (_prog(prog, models), ctl, plant, nsub, record, track_ranges)
    _dispatch(fn, B, exact64, head, (trace, acc), unit)
    out = []
    for b, r in enumerate(runs):
        nb = int(steps[b])
        out.append(RunResult(
            run=r, steps=nb, stats=dict(zip(STAT_FIELDS, map(float, acc.S[b]), strict=True)),
            codes=trace.code[b, :nb].copy() if record else None,
            dac=trace.dac[b, :nb].copy() if record else None,
            phys=trace.phys[b, :nb].copy() if record else None,
            overflow_counts=acc.OC[b].copy(), overflow_first=acc.OF[b].copy(),
            ranges=acc.R[b, : len(prog.graph)].copy() if track_ranges else None))
    return out


@dataclass
class CompareResult:
    """One fixed-point closed loop against the float reference, nothing recorded: the run's
    metrics and overflows, the closed-loop position differences (ADC codes vs the float
    closed loop of the scenario) and the open-loop force differences (the float controller
    fed the same ADC codes)."""

    run: Run
    steps: int
    stats: dict[str, float]
    overflow_counts: np.ndarray
    pos_diff_max_lsb: int
    pos_diff_rms_lsb: float
    fm_diff_max_lsb: int
    fs_diff_max_lsb: int
    fm_diff_rms_lsb: float
    fs_diff_rms_lsb: float
    steps_run: int
    pos_beyond_steps: int = 0  #: steps with a position difference above the bound
    force_beyond_steps: int = 0  #: steps with a force difference above the bound

    @property
    def name(self) -> str:
        return self.run.scenario.name

    @property
    def axis(self) -> int:
        return self.run.axis

    @property
    def stopped(self) -> bool:
        """Stopped early: a limit was exceeded (the figures cover ``steps_run`` steps)."""
        return self.steps_run < self.steps

    @property
    def overflow_total(self) -> int:
        return int(self.overflow_counts.sum())


def simulate_vs_float(runs: Sequence[Run], float_model: FloatController,
                      reference: dict[tuple[str, int], np.ndarray],
                      limits: tuple[float, ...] | None = None, nsub: int = 2
                      ) -> list[CompareResult]:
    """Fixed-point closed loops with the float controller in lock-step (module doc of
    :class:`CompareResult`); ``reference``: the float closed loop's ADC codes per
    :attr:`Run.key` (scenario name, axis). ``limits`` = (position LSB, force LSB,
    overflows): a run stops once it exceeds one (its verdict is then known; none by
    default), then optionally (position LSB, force LSB) bounds: the steps beyond them are
    counted. Runs of one engine share a kernel call, split over threads."""
    out: list[CompareResult | None] = [None] * len(runs)
    groups: dict[tuple[bool, str | None, bool], list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault((r.model.exact_int64, _wide_key(r.model), r.arm is not None),
                          []).append(i)
    names = sorted(reference)
    Cmp = vm.Cmp
    for (exact64, _, _), idx in groups.items():
        part = [runs[i] for i in idx]
        eng = vm if exact64 else vm.pure()
        prog = _program(part[0].model.graph)
        plant = _plant(part)
        wide = _wide([r.model for r in part], int(plant.NSTEPS.sum()))
        exact64 = exact64 or wide is not None
        nmax = int(plant.NSTEPS.max())
        REF = np.zeros((len(names), nmax, 2), dtype=np.int64)
        for j, nm in enumerate(names):
            c = reference[nm]
            REF[j, : min(len(c), nmax)] = c[:nmax]
        REFI = np.array([names.index(r.key) for r in part], dtype=np.int64)
        B = len(part)
        ctl = _ctl([r.model for r in part], prog, exact64, wide is not None)
        fctl = _ctl([float_model.at_axis(r.axis) for r in part], prog, True)  # each run's axis
        eng = (wide_kernel(prog, wide) if wide is not None
               else _compiled(eng, prog, ctl, int(plant.NSTEPS.sum()),
                              _lowered([r.model for r in part])))
        acc = _acc(B, prog, Arithmetic.FIXED, exact64, False)
        C = np.zeros((B, len(Cmp)))
        lim = tuple(limits or ()) + (np.inf,) * (5 - len(limits or ()))
        LIM = np.tile(np.array(lim, dtype=np.float64), (B, 1))
        head = (_prog(prog, [r.model for r in part]), ctl, fctl, REF, REFI, plant, LIM, nsub)
        unit = _pairs(part)
        fn = (eng.closed_loop_fixed_vs_float, eng.closed_loop_fixed_vs_float_arm)[unit - 1]
        _dispatch(fn, B, exact64, head, (acc, C), unit)
        for b, (i, r) in enumerate(zip(idx, part, strict=True)):
            n = max(1, int(C[b, Cmp.STEPS_RUN]))
            out[i] = CompareResult(
                r, int(plant.NSTEPS[b]), dict(zip(STAT_FIELDS, map(float, acc.S[b]),
                                                  strict=True)),
                acc.OC[b].copy(), int(C[b, Cmp.POS_DIFF_MAX]),
                round(float(np.sqrt(C[b, Cmp.POS_DIFF_SUM2] / (2 * n))), 6),
                int(C[b, Cmp.FM_DIFF_MAX]), int(C[b, Cmp.FS_DIFF_MAX]),
                round(float(np.sqrt(C[b, Cmp.FM_DIFF_SUM2] / n)), 6),
                round(float(np.sqrt(C[b, Cmp.FS_DIFF_SUM2] / n)), 6),
                int(C[b, Cmp.STEPS_RUN]), int(C[b, Cmp.POS_BEYOND]),
                int(C[b, Cmp.FORCE_BEYOND]))
    return [r for r in out if r is not None]


def _dispatch(fn: Callable[..., None], B: int, parallel: bool, head: tuple[Any, ...],
              tail: tuple[Any, ...], unit: int = 1) -> None:
    """Call a kernel over batch rows [b0, b1) — in threads when compiled (nogil); every
    bound a multiple of ``unit`` (the rows of one device)."""
    n = _threads(B // unit) if parallel else 1
    if n == 1:
        fn(*head, 0, B, *tail)
        return
    bounds = np.linspace(0, B // unit, n + 1).astype(int) * unit
    with ThreadPoolExecutor(max_workers=n) as ex:
        futs = [ex.submit(fn, *head, int(bounds[i]), int(bounds[i + 1]), *tail)
                for i in range(n) if bounds[i + 1] > bounds[i]]
        for f in futs:
            f.result()


def on_axes(model: Model | Design, n: int, axes: Sequence[int] | None) -> list[Model]:
    """``n`` runs of one controller, run b on axis ``axes[b]`` (its per-axis constants;
    None: every run on axis 0)."""
    m = as_model(model)
    if axes is None:
        return [m] * n
    if len(axes) != n:
        raise ValueError(f"{len(axes)} axes for {n} runs")
    return [m.at_axis(k) for k in axes]


def open_loop(model: Model | Design, codes: Sequence[np.ndarray], track_ranges: bool = False,
              axes: Sequence[int] | None = None
              ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray | None]:
    """Run the controller alone on recorded ADC codes: one (N, 2) array per run, run b on
    axis ``axes[b]`` of the device (None: axis 0).

    Returns the DAC codes per run, overflow counts (B, nq), first overflow steps (B, nq) and
    (optionally) node ranges (B, n_nodes, 2).
    """
    return open_loop_batch(on_axes(model, len(codes), axes), codes, track_ranges)


def open_loop_batch(models: Sequence[Model | Design], codes: Sequence[np.ndarray],
                    track_ranges: bool = False
                    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray | None]:
    """Open loop over a batch: run b is models[b] fed codes[b] (same graph and engine).

    Returns the output codes per run, overflow counts (B, nq), first overflow steps (B, nq)
    and (optionally) node ranges (B, n_nodes, 2)."""
    outs, OC, OF, R, _, _ = _open_loop(models, codes, track_ranges)
    return outs, OC, OF, R


def values_at_end(model: Model | Design, codes: np.ndarray) -> dict[str, float]:
    """Every node's value at the last step of the controller fed ``codes`` (open loop; the
    raw integers of a fixed-point design, real values of the float reference)."""
    *_, last, _ = _open_loop([model], [codes], False)
    return {n.name: float(v) for n, v in zip(as_model(model).graph, last[0], strict=True)}


@dataclass(frozen=True)
class _OpenBatch:
    """An open-loop batch ready to run: the program, the engine module, the codes padded to
    one array (CODES[b, k, input]) and the controller arrays."""

    models: list[Model]
    prog: Program
    eng: Any
    exact64: bool
    CODES: np.ndarray
    steps: np.ndarray
    ctl: vm.Ctl

    @property
    def head(self) -> tuple[Any, ...]:
        return (_prog(self.prog, self.models), self.ctl, self.CODES, self.steps)


def _open_batch(models: Sequence[Model | Design], codes: Sequence[np.ndarray]) -> _OpenBatch:
    ms = [as_model(m) for m in models]
    prog = _program(ms[0].graph)
    arithmetic = ms[0].arithmetic
    eng, exact64 = _engine(ms[0])
    if any(m.exact_int64 != exact64 or m.arithmetic != arithmetic for m in ms):
        raise ValueError("open_loop_batch needs models of one engine")
    wide = _wide(ms, sum(len(c) for c in codes))
    exact64 = exact64 or wide is not None
    B = len(codes)
    steps = np.array([len(c) for c in codes], dtype=np.int64)
    nmax = int(steps.max()) if B else 0
    CODES = np.zeros((B, nmax, len(prog.graph.inputs)), dtype=np.int32)
    for b, c in enumerate(codes):
        CODES[b, : len(c)] = c
    ctl = _ctl(ms, prog, exact64, wide is not None)
    eng = (wide_kernel(prog, wide) if wide is not None
           else _compiled(eng, prog, None if arithmetic is Arithmetic.FLOAT else ctl,
                          int(steps.sum()), _lowered(ms)))
    return _OpenBatch(ms, prog, eng, exact64, CODES, steps, ctl)


def _open_loop(models: Sequence[Model | Design], codes: Sequence[np.ndarray],
               track_ranges: bool
               ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray | None,
                          np.ndarray, np.ndarray]:
    ob = _open_batch(models, codes)
    prog, B, steps = ob.prog, len(codes), ob.steps
    arithmetic = ob.models[0].arithmetic
    OUT = np.zeros((B, ob.CODES.shape[1], len(prog.graph.outputs)), dtype=np.int32)
    acc = _acc(B, prog, arithmetic, ob.exact64, track_ranges, last=True,
               slots=_slots(ob.models, prog))
    fn = ob.eng.open_loop_float if arithmetic is Arithmetic.FLOAT else ob.eng.open_loop_fixed
    _dispatch(fn, B, ob.exact64, (*ob.head, track_ranges), (OUT, acc))
    nn = len(prog.graph)
    return ([OUT[b, : steps[b]].copy() for b in range(B)], acc.OC, acc.OF,
            acc.R[:, :nn] if track_ranges else None, acc.LAST[:, :nn], acc.OH)


def overflow_sides(model: Model | Design, codes: Sequence[np.ndarray],
                   axes: Sequence[int] | None = None, track_ranges: bool = False
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The controller fed ``codes`` (open loop, run b on axis ``axes[b]``): per run and cell
    (B, nq) the steps its result passed its range above (saturated or wrapped high) and below,
    and (``track_ranges``) every node's range (B, n_nodes, 2)."""
    _, OC, _, R, _, OH = _open_loop(on_axes(model, len(codes), axes), codes, track_ranges)
    return OH, OC - OH, R


def fast_engine(model: Model | Design) -> bool:
    """Whether a model runs on a compiled engine (int64, or a double-word design kernel),
    not on the exact Python-integer one (about 14 k steps/s)."""
    m = as_model(model)
    return m.exact_int64 or _wide([m], None) is not None


def record_nodes(model: Model | Design, codes: Sequence[np.ndarray], nodes: Sequence[str],
                 axes: Sequence[int] | None = None) -> list[np.ndarray]:
    """The controller fed ``codes`` (open loop: one (N, n_inputs) array per run, run b on axis
    ``axes[b]``), recording
    the named nodes at every step: one (N, len(nodes)) array per run, the raw integers of a
    fixed-point design (int64, or Python integers on the exact engine), real values of the
    float reference (a register: the value it holds during the step)."""
    ob = _open_batch(on_axes(model, len(codes), axes), codes)
    g = ob.prog.graph
    idx = {n.name: i for i, n in enumerate(g)}
    NODES = np.array([idx[n] for n in nodes], dtype=np.int64)
    float_ = ob.models[0].arithmetic is Arithmetic.FLOAT
    dtype = np.float64 if float_ else (np.int64 if ob.exact64 else object)
    B = len(codes)
    REC = np.zeros((B, ob.CODES.shape[1], len(nodes)), dtype=dtype)
    acc = _acc(B, ob.prog, ob.models[0].arithmetic, ob.exact64, False)
    fn = ob.eng.open_loop_record_float if float_ else ob.eng.open_loop_record_fixed
    _dispatch(fn, B, ob.exact64, (*ob.head, NODES), (REC, acc))
    return [REC[b, : ob.steps[b]].copy() for b in range(B)]


def real_values(model: Model | Design, names: Sequence[str], rec: np.ndarray) -> np.ndarray:
    """Values :func:`record_nodes` recorded (one run: steps × names) as real numbers: a
    fixed-point design's raw integers times each node's LSB (a Boolean: 0 or 1), the float
    reference's as they are."""
    m = as_model(model)
    if not isinstance(m, FixedController):
        return np.asarray(rec, dtype=np.float64)
    d, g = m.design, m.graph
    out = np.empty(rec.shape, dtype=np.float64)
    for j, n in enumerate(names):
        scale = 1.0 if g.is_boolean(n) else float(d.fx(n).lsb)
        out[:, j] = np.array([float(int(v)) for v in rec[:, j]]) * scale
    return out


@dataclass(frozen=True)
class NodeDiffs:
    """Fixed against float, node by node over open-loop runs (:func:`diff_nodes`); arrays
    (B, n_nodes) in the graph's node order."""

    diff_max_lsb: np.ndarray  #: a number's largest |fixed − float| in its LSB (0: not compared)
    diff_at: np.ndarray  #: the step of it (−1: never differs)
    float_peak: np.ndarray  #: a number's largest |value| on the float side
    first_split: np.ndarray  #: a decision's (Boolean, segment) first step differing (−1: never)
    split_steps: np.ndarray  #: a decision's number of steps differing


def diff_nodes(design: Design, float_model: FloatController,
               codes: Sequence[np.ndarray], axes: Sequence[int] | None = None) -> NodeDiffs:
    """The fixed-point design and the float reference controller fed the same ``codes``
    (open loop, each from its own reset; run b on axis ``axes[b]``), compared at every step
    and node."""
    ob = _open_batch(on_axes(design, len(codes), axes), codes)
    g = ob.prog.graph
    LSB = np.zeros(len(g))
    for j, n in enumerate(g):
        if g.is_decision(n.name):  # compared as a decision: the same value or not
            LSB[j] = -1.0 if g.is_boolean(n.name) else -float(design.fx(n.name).lsb)
        elif n.op not in (Op.TABLE, Op.INPUT):
            LSB[j] = float(design.fx(n.name).lsb)
    B = len(codes)
    fctl = _ctl(on_axes(float_model, B, axes), ob.prog, True)
    acc = _acc(B, ob.prog, Arithmetic.FIXED, ob.exact64, False)
    D, AT = np.zeros((B, len(g))), np.full((B, len(g)), -1, dtype=np.int64)
    PEAK = np.zeros((B, len(g)))
    FIRST, NDIFF = np.full((B, len(g)), -1, dtype=np.int64), np.zeros((B, len(g)), np.int64)
    head = (_prog(ob.prog, ob.models), ob.ctl, fctl, ob.CODES, ob.steps, LSB)
    _dispatch(ob.eng.open_loop_diff, B, ob.exact64, head, (D, AT, PEAK, FIRST, NDIFF, acc))
    return NodeDiffs(D, AT, PEAK, FIRST, NDIFF)
