"""Batch evaluation of fixed-point designs against the float reference, in one process, over
local worker processes, or on a Dask cluster — with identical results.

Every (design, scenario) pair is one closed loop with the bit-accurate controller and the float
controller in lock-step (:func:`~fxp_bilateral.engines.sim.simulate_vs_float`): nothing is
recorded, so a batch of hundreds of runs stays small in memory. The batch is one call of the
compiled kernel (threads over the runs) per chunk; ``jobs > 1`` sends chunks to local worker
processes, ``scheduler`` to an existing Dask cluster (``dask.distributed``). The results do not
depend on how the batch was split: every run is computed alone, start to end, by the same code.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..engines.sim import FloatController, axis_runs, simulate_vs_float
from ..errors import UserError
from ..fixedpoint.design import Design
from ..metrics import scenario_metrics
from ..params import Params, Scenario
from ..tolerance import Tolerance, judge, largest_judged

if TYPE_CHECKING:
    from ..run import Run

Progress = Callable[[int], None]  #: called with the number of runs just finished
CONNECT_TIMEOUT_S = 10  #: how long --scheduler waits for the Dask scheduler


@dataclass(frozen=True)
class RunFigures:
    """One design on one scenario, against the float reference (see docs/reference.md)."""

    scenario: str
    steps: int
    pos_diff_max_lsb: int
    pos_diff_rms_lsb: float
    fm_diff_max_lsb: int
    fs_diff_max_lsb: int
    fm_diff_rms_lsb: float
    fs_diff_rms_lsb: float
    overflow_count: int
    overflow_by_node: dict[str, int]
    pos_err_rms_um: float
    force_err_contact_rms_mN: float
    steps_run: int
    axis: int = 0  #: the axis pair (``[axes] n`` > 1); a merged figure: its worst axis
    adc_saturated_steps: int = 0  #: steps with a position outside the ADC range
    pos_beyond_steps: int = 0  #: steps with a position difference above the tolerance's adc
    force_beyond_steps: int = 0  #: steps with a force difference above its dac
    force_err_rms_mN: float = 0.0  #: RMS of f_h − f_e over the run

    @classmethod
    def worst(cls, rs: Sequence[RunFigures]) -> RunFigures:
        """One scenario's figures over its axes: each figure's worst axis (maxima of the
        differences and errors, overflows summed, the fewest steps run); ``axis`` names the
        axis of the largest position difference."""
        if len(rs) == 1:
            return rs[0]
        by_node: dict[str, int] = {}
        for r in rs:
            for k, v in r.overflow_by_node.items():
                by_node[k] = by_node.get(k, 0) + v
        w = max(rs, key=lambda r: (r.pos_diff_max_lsb, r.force_diff_max_lsb))
        return cls(
            rs[0].scenario, rs[0].steps, max(r.pos_diff_max_lsb for r in rs),
            max(r.pos_diff_rms_lsb for r in rs), max(r.fm_diff_max_lsb for r in rs),
            max(r.fs_diff_max_lsb for r in rs), max(r.fm_diff_rms_lsb for r in rs),
            max(r.fs_diff_rms_lsb for r in rs), sum(r.overflow_count for r in rs), by_node,
            max(r.pos_err_rms_um for r in rs), max(r.force_err_contact_rms_mN for r in rs),
            min(r.steps_run for r in rs), w.axis, sum(r.adc_saturated_steps for r in rs),
            max(r.pos_beyond_steps for r in rs), max(r.force_beyond_steps for r in rs),
            max(r.force_err_rms_mN for r in rs))

    @property
    def stopped(self) -> bool:
        """Stopped early on exceeding the tolerance: figures over ``steps_run`` steps only."""
        return self.steps_run < self.steps

    @property
    def force_diff_max_lsb(self) -> int:
        return max(self.fm_diff_max_lsb, self.fs_diff_max_lsb)


@dataclass(frozen=True)
class DesignFigures:
    """A design on every scenario: its worst figures and whether it meets a tolerance."""

    runs: tuple[RunFigures, ...]  #: every (scenario, axis), scenario by scenario
    #: the float reference's metrics per (scenario, axis), for a ``figures`` tolerance
    reference: dict[tuple[str, int], dict[str, float]] = field(default_factory=dict)
    lsb: tuple[float, float] = (0.0, 0.0)  #: one ADC LSB [um] and one DAC LSB [mN]
    #: the (position, force) bounds the steps beyond were counted at (inf: not counted)
    beyond_bounds: tuple[float, float] = (math.inf, math.inf)

    @property
    def by_scenario(self) -> tuple[RunFigures, ...]:
        """One figure per scenario: its worst axis (:meth:`RunFigures.worst`)."""
        out: dict[str, list[RunFigures]] = {}
        for r in self.runs:
            out.setdefault(r.scenario, []).append(r)
        return tuple(RunFigures.worst(rs) for rs in out.values())

    def scenarios_json(self) -> dict[str, Any]:
        """Per scenario its figures (the worst axis), and with several axes ``axes``: the
        figures of each axis."""
        out: dict[str, Any] = {}
        for w in self.by_scenario:
            d = {k: v for k, v in w.__dict__.items() if k not in ("scenario", "axis")}
            axes = [r for r in self.runs if r.scenario == w.scenario]
            if len(axes) > 1:
                d["worst_axis"] = w.axis
                d["axes"] = [{k: v for k, v in r.__dict__.items() if k != "scenario"}
                             for r in axes]
            out[w.scenario] = d
        return out

    @property
    def pos_diff_max_lsb(self) -> int:
        return max(r.pos_diff_max_lsb for r in self.runs)

    @property
    def force_diff_max_lsb(self) -> int:
        return max(r.force_diff_max_lsb for r in self.runs)

    @property
    def overflow_count(self) -> int:
        return sum(r.overflow_count for r in self.runs)

    @property
    def stopped(self) -> bool:
        return any(r.stopped for r in self.runs)

    def meets(self, tol: Tolerance) -> bool:
        """Whether every run meets ``tol`` (tolerance.judge's rule, a run stopped early
        fails)."""
        if self.stopped:
            return False
        if tol.beyond > 0 and self.beyond_bounds != (tol.adc, tol.dac):
            raise ValueError(f"the steps beyond were counted at {self.beyond_bounds}, not at "
                             f"the tolerance's ({tol.adc:g}, {tol.dac:g}): evaluate with "
                             "counted= this tolerance")
        if largest_judged(tol):  # the largest differences: the common case, without dicts
            return (self.pos_diff_max_lsb <= tol.adc and self.force_diff_max_lsb <= tol.dac
                    and self.overflow_count <= tol.overflow
                    and not any(r.adc_saturated_steps for r in self.runs))
        runs = {f"{r.scenario} axis {r.axis}": r.__dict__ for r in self.runs}
        ref = {f"{s} axis {k}": m for (s, k), m in self.reference.items()}
        return judge(tol, runs, ref, self.lsb).ok

    def error_key(self) -> tuple[int, int, int]:
        return (self.overflow_count, self.pos_diff_max_lsb, self.force_diff_max_lsb)


def _figures(res: Any, names: Sequence[str]) -> RunFigures:
    s, n = res.stats, max(1, res.steps_run)
    nc = s["n_contact"]
    by_node = {nm: int(c) for nm, c in zip(names, res.overflow_counts, strict=True) if c}
    return RunFigures(
        res.name, res.steps, res.pos_diff_max_lsb, res.pos_diff_rms_lsb, res.fm_diff_max_lsb,
        res.fs_diff_max_lsb, res.fm_diff_rms_lsb, res.fs_diff_rms_lsb, res.overflow_total,
        by_node, round(1e6 * float(np.sqrt(s["sum_e2"] / n)), 6),
        round(1e3 * float(np.sqrt(s["sum_efc2"] / nc)) if nc else 0.0, 6), res.steps_run,
        res.axis, int(s["adc_sat_steps"]), res.pos_beyond_steps, res.force_beyond_steps,
        round(1e3 * float(np.sqrt(s["sum_ef2"] / n)), 6))


#: (position, force, overflow) limits a run stops beyond, then the (position, force) bounds
#: whose exceeding steps are counted (a ``beyond`` tolerance)
Limits = tuple[float, float, float, float, float]


def _run_chunk(args: tuple[Params, list[Design], list[Scenario], FloatController,
                           dict[tuple[str, int], np.ndarray], Limits]) -> list[RunFigures]:
    """Worker: every design of the chunk on every scenario and axis (one kernel batch)."""
    params, designs, scenarios, float_model, reference, limits = args
    runs = [r for d in designs for sc in scenarios for r in axis_runs(params, sc, d)]
    names = [n.name for n in designs[0].graph.quantized] if designs else []
    return [_figures(r, names)
            for r in simulate_vs_float(runs, float_model, reference, limits)]


def evaluate(pipe: Run, designs: Sequence[Design], scenarios: Sequence[Scenario],
             jobs: int = 1, scheduler: str | None = None, progress: Progress | None = None,
             chunk: int | None = None, stop_beyond: Tolerance | None = None,
             counted: Tolerance | None = None) -> list[DesignFigures]:
    """Each design on every scenario and axis, against the pipeline's float reference (its float
    controller, and the ADC codes of its float closed loops). Split over ``jobs`` local
    processes or a Dask ``scheduler`` address. ``stop_beyond``: stop a run as soon as it
    exceeds this tolerance (its design fails it; the figures then cover the steps run, see
    :attr:`RunFigures.stopped`). The steps beyond the ``adc``/``dac`` bounds of ``counted``
    (default: ``stop_beyond``) are counted (a ``beyond`` tolerance's figures)."""
    designs = list(designs)
    if not designs:
        return []
    floats = pipe.float_runs(scenarios)
    reference = {r.key: r.codes for r in floats if r.codes is not None}
    ref_metrics = {r.key: {k: float(v) for k, v in scenario_metrics(r).items()
                           if k in ("pos_err_rms_um", "force_err_rms_mN",
                                    "force_err_contact_rms_mN")}
                   for r in floats}
    lsb = (1e6 * pipe.cfg.params.LSB_x, 1e3 * pipe.cfg.params.LSB_f)
    params, float_model = pipe.cfg.params, pipe.float_model
    ns = len(scenarios)
    workers = max(1, jobs)
    per = chunk or max(1, -(-len(designs) // (4 * workers)))  # ~4 chunks per worker
    parts = [designs[i:i + per] for i in range(0, len(designs), per)]
    stop = ((math.inf,) * 3 if stop_beyond is None else
            (float(stop_beyond.adc), float(stop_beyond.dac), float(stop_beyond.overflow))
            if largest_judged(stop_beyond) else
            (math.inf, math.inf, float(stop_beyond.overflow)))
    count = counted or stop_beyond
    limits: Limits = (*stop, *((float(count.adc), float(count.dac)) if count is not None
                               else (math.inf, math.inf)))
    args = [(params, p, list(scenarios), float_model, reference, limits) for p in parts]
    results: list[list[RunFigures]]
    if scheduler is not None:
        results = _on_dask(scheduler, args, progress, ns)
    elif workers > 1:
        results = _on_processes(workers, args, progress, ns)
    else:
        results = []
        for a in args:
            results.append(_run_chunk(a))
            if progress:
                progress(len(a[1]) * ns)
    flat = [f for part in results for f in part]
    nr = ns * params.axes.n  # runs per design
    return [DesignFigures(tuple(flat[i * nr:(i + 1) * nr]), ref_metrics, lsb, limits[3:])
            for i in range(len(designs))]


def _collect(futs: Sequence[Any], args: list[Any], progress: Progress | None, ns: int
             ) -> list[list[RunFigures]]:
    """The chunks' results in order, reporting progress as each arrives."""
    out = []
    for a, f in zip(args, futs, strict=True):
        out.append(f.result())
        if progress:
            progress(len(a[1]) * ns)
    return out


def _on_processes(workers: int, args: list[Any], progress: Progress | None, ns: int
                  ) -> list[list[RunFigures]]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    # the compiled kernels release the GIL and use threads: each worker takes one core
    env = {"NUMBA_NUM_THREADS": "1"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        ctx = mp.get_context("spawn")  # no fork of a process holding numba threads
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
            return _collect([ex.submit(_run_chunk, a) for a in args], args, progress, ns)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _on_dask(address: str, args: list[Any], progress: Progress | None, ns: int
             ) -> list[list[RunFigures]]:
    try:
        from distributed import Client
    except ImportError:
        raise UserError("--scheduler needs dask.distributed; install it (pip install "
                        "'fxp-bilateral[dask]')") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except ValueError:
        raise UserError(f"--scheduler {address}: not a Dask scheduler address; give one like "
                        "tcp://host:8786") from None
    except (OSError, TimeoutError) as e:
        raise UserError(f"--scheduler {address}: no Dask scheduler answered within "
                        f"{CONNECT_TIMEOUT_S} s ({e.__class__.__name__}); check the address "
                        "and that the scheduler runs") from None
    try:
        return _collect(client.map(_run_chunk, args, pure=False), args, progress, ns)
    finally:
        client.close()
