"""Closed-loop simulation as data: per scenario the time series as numpy arrays and the
metrics; the fixed-point engine judged against the float reference and the tolerance."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..engines.differences import compare_with_float
from ..engines.divergence import Divergence, divergence
from ..engines.models import FixedController, FloatController, as_model
from ..engines.sim import RunResult, fast_engine, real_values, record_nodes
from ..errors import UserError
from ..fileio import check_png
from ..metrics import scenario_metrics, worst_axis
from ..model.graph import Graph, Op
from ..pipeline import Pipeline
from ..textable import table
from ..tolerance import Tolerance, Verdict, judge, largest_judged, parse_tolerance

Log = Callable[[str], None]
ENGINES = ("float", "fixed")


@dataclass(frozen=True)
class Trace:
    """One scenario's closed loop: every array has one entry per control period k, sampled
    at t_k (before that period's forces act)."""

    scenario: str
    engine: str  #: "float" (the reference) or "fixed" (the bit-accurate controller)
    t: np.ndarray  #: time [s]
    code_m: np.ndarray  #: master position ADC code
    code_s: np.ndarray  #: slave position ADC code
    dac_m: np.ndarray  #: master force DAC code
    dac_s: np.ndarray  #: slave force DAC code
    f_m: np.ndarray  #: the master force the code applies [N]
    f_s: np.ndarray  #: the slave force the code applies [N]
    x_m: np.ndarray  #: master position [m]
    x_s: np.ndarray  #: slave position [m]
    f_h: np.ndarray  #: operator's hand force [N]
    f_e: np.ndarray  #: wall force [N]
    v_m: np.ndarray  #: master velocity [m/s]
    v_s: np.ndarray  #: slave velocity [m/s]
    metrics: dict[str, Any]  #: the simulation metrics (docs/reference.md)
    run: RunResult = field(repr=False)  #: the engine's own record

    @classmethod
    def of(cls, r: RunResult, extra: dict[str, Any] | None = None) -> Trace:
        assert r.codes is not None and r.dac is not None and r.phys is not None
        p = r.run.params
        m = scenario_metrics(r)
        m.update(extra or {})
        ph = r.phys
        return cls(r.name, str(r.run.model.arithmetic.value), np.arange(r.steps) * p.controller.Ts,
                   r.codes[:, 0], r.codes[:, 1], r.dac[:, 0], r.dac[:, 1],
                   r.dac[:, 0] * p.LSB_f, r.dac[:, 1] * p.LSB_f, ph[:, 0], ph[:, 1], ph[:, 2],
                   ph[:, 3], ph[:, 4], ph[:, 5], m, r)

    def to_json(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "engine": self.engine, "metrics": self.metrics}


@dataclass(frozen=True)
class Simulation:
    """The closed loops of some scenarios on one engine; for the fixed engine also the float
    reference of the same scenarios and the verdict of the design against the tolerance."""

    engine: str
    #: by scenario name, in the config's order (several axes: axis 0's time series)
    traces: dict[str, Trace]
    reference: dict[str, Trace] | None = None  #: fixed engine: the float runs
    verdict: Verdict | None = None  #: fixed engine: the design against the tolerance
    design_hash: str | None = None  #: fixed engine: the design that ran
    #: ``[axes] n`` > 1: every axis's trace by scenario name (empty: one axis)
    axes: dict[str, tuple[Trace, ...]] = field(default_factory=dict)
    axes_reference: dict[str, tuple[Trace, ...]] = field(default_factory=dict)
    #: fixed engine: where fixed and float part, node by node (None on the exact engine)
    divergence: Divergence | None = None

    @classmethod
    def of(cls, engine: str, traces: list[Trace], reference: list[Trace] | None = None,
           tol: Tolerance | None = None, design_hash: str | None = None,
           div: Divergence | None = None) -> Simulation:
        """The simulation of traces listed scenario by scenario, axis by axis."""
        def group(ts: list[Trace]) -> dict[str, list[Trace]]:
            out: dict[str, list[Trace]] = {}
            for t in ts:
                out.setdefault(t.scenario, []).append(t)
            return out
        by = group(traces)
        ref = None if reference is None else group(reference)
        several = any(len(v) > 1 for v in by.values())
        verdict = None
        if tol is not None:
            def keyed(g: dict[str, list[Trace]]) -> dict[str, dict[str, Any]]:
                return {(n if len(ts) == 1 else f"{n} axis {t.run.axis}"): t.metrics
                        for n, ts in g.items() for t in ts}
            p = traces[0].run.run.params
            verdict = judge(tol, keyed(by), None if ref is None else keyed(ref),
                            (1e6 * p.LSB_x, 1e3 * p.LSB_f))
        return cls(engine, {n: ts[0] for n, ts in by.items()},
                   None if ref is None else {n: ts[0] for n, ts in ref.items()}, verdict,
                   design_hash, {n: tuple(ts) for n, ts in by.items()} if several else {},
                   {n: tuple(ts) for n, ts in ref.items()} if several and ref else {}, div)

    @property
    def results(self) -> list[RunResult]:
        """Every run: scenario by scenario, axis by axis."""
        if self.axes:
            return [t.run for ts in self.axes.values() for t in ts]
        return [t.run for t in self.traces.values()]

    @property
    def reference_results(self) -> list[RunResult] | None:
        if self.reference is None:
            return None
        if self.axes_reference:
            return [t.run for ts in self.axes_reference.values() for t in ts]
        return [t.run for t in self.reference.values()]

    def metrics(self, scenario: str) -> dict[str, Any]:
        """A scenario's metrics; several axes: each figure's worst axis
        (:func:`~fxp_bilateral.metrics.worst_axis`)."""
        if scenario in self.axes:
            return worst_axis([t.metrics for t in self.axes[scenario]])
        return self.traces[scenario].metrics

    def scenario_json(self, scenario: str) -> dict[str, Any]:
        """:meth:`metrics`, and with several axes ``axes``: each axis's own metrics."""
        out = self.metrics(scenario)
        if scenario in self.axes:
            out["axes"] = [t.metrics for t in self.axes[scenario]]
        return out

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"engine": self.engine,
                               "scenarios": {n: self.scenario_json(n) for n in self.traces}}
        if self.design_hash is not None:
            out["design_hash"] = self.design_hash
        if self.verdict is not None:
            out["verdict"] = self.verdict.to_json()
        if self.divergence is not None:
            out["divergence"] = self.divergence.to_json()
        return out

    def warnings(self) -> list[str]:
        """One line per scenario whose positions left the ADC range."""
        out = []
        for name in self.traces:
            t = self.traces[name]
            n = self.metrics(name)["adc_saturated_steps"]
            if n:
                p = t.run.run.params
                out.append(f"scenario {name}: ADC saturated in {n} of {t.metrics['steps']} "
                           f"steps (a position outside ±{p.sensors.adc_range:g} m, the ADC "
                           "range); keep the trajectory inside it or raise [sensors] "
                           "adc_range")
        return out

    def table(self) -> str:
        """The metrics table, and for the fixed engine one line per scenario with the
        figures against the float reference (those outside the tolerance marked), then the
        verdict."""
        return simulation_table(self)

    def rows(self) -> list[tuple[str, dict[str, Any]]]:
        """(label, metrics) per scenario, or per scenario and axis."""
        if not self.axes:
            return [(n, t.metrics) for n, t in self.traces.items()]
        return [(f"{n} axis {t.run.axis}", t.metrics) for n, ts in self.axes.items()
                for t in ts]

    def plot(self, path: Path, force: bool = False, title: str | None = None) -> list[Path]:
        """Fig. 7 of these runs (PNG; the fixed engine with the float reference overlaid);
        beyond three axes one page per three (``STEM_axesA-B.png`` beside ``path``, the
        first three in ``path``). Returns the files written."""
        ref = self.reference_results
        if title is None:
            title = f"{self.engine} engine" + (" (black: float reference)" if ref else "")
        return plot_pages(self.results, ref, Path(path), title, force)

    def plot_arm(self, path: Path, force: bool = False, title: str | None = None) -> None:
        """The planar2 arm's figure of these runs (PNG, :mod:`fxp_bilateral.plot_arm`):
        end-effector paths in the plane and Cartesian forces, per scenario."""
        from ..fileio import write_with
        from ..plot_arm import arm_figure

        check_png(path)
        arm = self.results[0].run.arm
        if arm is None:
            raise UserError(f"{path}: the arm figure needs [axes] plant = \"planar2\"")
        write_with(Path(path), lambda p: arm_figure(self.results, arm, p,
                                                    title or f"{self.engine} engine"),
                   force=force)

    def node_values(self, names: Sequence[str]) -> dict[tuple[str, int], dict[str, np.ndarray]]:
        """Named internal nodes of every run (scenario, axis) at every step, real values
        (:func:`node_values`): ``NAME`` the engine's; for the fixed engine also
        ``NAME_float``, the float reference controller fed the same codes."""
        return node_values(self.results, names)

    def write_traces(self, path: Path, force: bool = False, nodes: Sequence[str] = ()) -> None:
        """The time series as CSV or NPZ (by the extension; docs/reference.md), with the
        named internal nodes' columns (:meth:`node_values`)."""
        from ..traces import write_traces

        write_traces(Path(path), self.results, force=force, nodes=self.node_values(nodes))


def node_values(runs: Sequence[RunResult], names: Sequence[str]
                ) -> dict[tuple[str, int], dict[str, np.ndarray]]:
    """Named internal nodes of recorded runs (one model) at every step, real values
    (:func:`~fxp_bilateral.engines.sim.record_nodes` on each run's ADC codes): ``NAME`` the
    runs' controller's; a fixed-point design's also ``NAME_float``, the float reference
    controller fed the same codes (open loop, from its reset)."""
    if not names:
        return {r.key: {} for r in runs}
    model = as_model(runs[0].run.model)
    check_nodes(model.graph, names)
    codes = [r.codes for r in runs]
    axes = [r.axis for r in runs]
    raw = record_nodes(model, codes, names, axes)  # type: ignore[arg-type]
    out: dict[tuple[str, int], dict[str, np.ndarray]] = {}
    flt = (record_nodes(FloatController(model.graph), codes, names,  # type: ignore[arg-type]
                        axes)
           if isinstance(model, FixedController) else None)
    for b, r in enumerate(runs):
        vals = real_values(model, names, raw[b])
        cols: dict[str, np.ndarray] = {}
        for j, n in enumerate(names):  # each node, then its float twin beside it
            cols[n] = vals[:, j]
            if flt is not None:
                cols[n + "_float"] = flt[b][:, j].astype(np.float64)
        out[r.key] = cols
    return out


def plot_pages(runs: list[RunResult], ref: list[RunResult] | None, path: Path, title: str,
               force: bool) -> list[Path]:
    """:meth:`Simulation.plot`: every page checked writable, then each written atomically."""
    from ..fileio import check_writable, write_with
    from ..plot import fig7, fig7_pages

    check_png(path)
    pages = fig7_pages(path, runs, ref)
    for f, *_ in pages:
        check_writable(f, force)  # every page, before any is written
    for f, rs, over, label in pages:
        full = f"{title}, {label}" if label else title

        def draw(p: Path, r: list[RunResult] = rs, o: list[RunResult] | None = over,
                 t: str = full) -> None:
            fig7(r, p, overlay=o, title=t)
        write_with(f, draw, force=force)
    return [f for f, *_ in pages]


def check_nodes(graph: Graph, names: Sequence[str]) -> None:
    """Every name a node of the graph (UserError naming the first that is not, with the
    nearest name)."""
    import difflib

    known = [n.name for n in graph]
    for n in names:
        if n not in known:
            near = difflib.get_close_matches(n, known, n=1)
            hint = f"did you mean {near[0]}? " if near else ""
            raise UserError(f"--node {n}: the controller has no node '{n}'; {hint}"
                            "`fxp-bilateral design` lists the computed ones (registers, "
                            "named in the controller's module, too)")
        if graph[n].op is Op.TABLE:
            raise UserError(f"--node {n}: '{n}' is a table (its entries, not a value per "
                            "step); name a node that reads it")


def tolerance_of(pipe: Pipeline, tolerance: Tolerance | str | None) -> Tolerance:
    """A tolerance, ``adc=N,dac=N,overflow=N`` over the config's, or the config's."""
    base = pipe.cfg.params.tolerance
    if tolerance is None:
        return base
    return parse_tolerance(tolerance, base) if isinstance(tolerance, str) else tolerance


def simulate(pipe: Pipeline, scenario: str = "all", engine: str = "float",
             tolerance: Tolerance | str | None = None, log: Log = lambda s: None
             ) -> Simulation:
    """Run the scenarios (``all`` or one name) closed loop on the float reference or the
    bit-accurate fixed-point controller; the fixed engine is compared with the float runs
    of the same scenarios and judged against ``tolerance`` (default: the config's)."""
    if engine not in ENGINES:
        raise UserError(f"unknown engine '{engine}'; choose float or fixed")
    scs = pipe.select(scenario)  # a bad name fails before any work
    tol = tolerance_of(pipe, tolerance)
    if engine == "float":
        return Simulation.of("float", [Trace.of(r) for r in pipe.float_runs(scs)])
    d = pipe.design
    nl = pipe.netlist
    if not nl.fits_int64:
        log(f"note: design {d.hash} needs {nl.max_work_bits}-bit intermediates (> 62); "
            "running the exact Python-integer engine (about 14 k steps/s)")
    fixed = pipe.fixed_runs(scs)
    ref = pipe.float_runs(scs)
    extra = compare_with_float(pipe.float_model, fixed, ref, (tol.adc, tol.dac))
    div = divergence(d, pipe.float_model, fixed) if fast_engine(d) else None
    return Simulation.of("fixed", [Trace.of(r, extra[r.key]) for r in fixed],
                         [Trace.of(r) for r in ref], tol, d.hash, div)


def fixed_report(pipe: Pipeline, scenario: str = "all") -> Simulation:
    """The fixed-point closed loops of the scenarios against their float twins."""
    return simulate(pipe, scenario, "fixed")


def _share(m: dict[str, Any], key: str, tol: Tolerance) -> str:
    """A count of steps as a share of the run, marked when beyond the tolerance's."""
    s = int(m[key]) / max(1, int(m["steps"]))
    return f"{100 * s:.3g} %" + (f" (> {100 * tol.beyond:g} %)" if s > tol.beyond else "")


def simulation_table(sim: Simulation) -> str:
    """:meth:`Simulation.table`."""
    rows = [("scenario", "pos rms", "pos max", "F rms", "F contact", "peak f_e", "sat",
             "ADC sat", "steps"),
            ("", "[um]", "[um]", "[mN]", "rms [mN]", "[N]", "", "", "")]
    for name, m in sim.rows():
        rows.append((name, f"{m['pos_err_rms_um']:.2f}", f"{m['pos_err_max_um']:.1f}",
                     f"{m['force_err_rms_mN']:.2f}", f"{m['force_err_contact_rms_mN']:.2f}",
                     f"{m['peak_fe_N']:.3f}", str(m["saturated_steps"]),
                     str(m["adc_saturated_steps"]), str(m["steps"])))
    lines = table(rows, "lrrrrrrrr")
    if sim.verdict is not None:
        tol = sim.verdict.tolerance
        for name, m in sim.rows():

            def mark(v: float, lim: float, judged: bool = largest_judged(tol)) -> str:
                return f"{v:g}" + (f" (> {lim:g})" if judged and v > lim else "")
            beyond = (f"; steps beyond {tol.adc:g} ADC / {tol.dac:g} DAC LSB: position "
                      f"{_share(m, 'pos_beyond_steps', tol)}, force "
                      f"{_share(m, 'force_beyond_steps', tol)}" if tol.beyond > 0 else "")
            lines.append(
                f"{name}: overflows {mark(m['overflow_count'], tol.overflow, True)}, closed-loop "
                f"position vs float max {mark(m['pos_diff_max_lsb'], tol.adc)} ADC LSB, "
                f"open-loop force vs float max {mark(m['fm_diff_max_lsb'], tol.dac)}/"
                f"{mark(m['fs_diff_max_lsb'], tol.dac)} DAC LSB (f_m/f_s){beyond}")
        lines.append(sim.verdict.line())
    if sim.divergence is not None:
        lines += sim.divergence.lines()
    return "\n".join(lines)
