"""Closed-loop simulation as data: per scenario the time series as numpy arrays and the
metrics; the fixed-point engine judged against the float reference and the tolerance."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..engines.compare import compare_with_float
from ..engines.sim import RunResult
from ..errors import UserError
from ..fileio import check_png
from ..metrics import scenario_metrics
from ..pipeline import Pipeline
from ..textable import table
from ..tolerance import Tolerance, Verdict, judge, parse_tolerance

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
        return cls(r.name, str(r.run.model.dialect.value), np.arange(r.steps) * p.controller.Ts,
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
    traces: dict[str, Trace]  #: by scenario name, in the config's order
    reference: dict[str, Trace] | None = None  #: fixed engine: the float runs
    verdict: Verdict | None = None  #: fixed engine: the design against the tolerance
    design_hash: str | None = None  #: fixed engine: the design that ran

    @property
    def results(self) -> list[RunResult]:
        return [t.run for t in self.traces.values()]

    def metrics(self, scenario: str) -> dict[str, Any]:
        return self.traces[scenario].metrics

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"engine": self.engine,
                               "scenarios": {n: t.metrics for n, t in self.traces.items()}}
        if self.design_hash is not None:
            out["design_hash"] = self.design_hash
        if self.verdict is not None:
            out["verdict"] = self.verdict.to_json()
        return out

    def warnings(self) -> list[str]:
        """One line per scenario whose positions left the ADC range."""
        out = []
        for name, t in self.traces.items():
            n = t.metrics["adc_saturated_steps"]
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
        rows = [("scenario", "pos rms", "pos max", "F rms", "F contact", "peak f_e", "sat",
                 "ADC sat", "steps"),
                ("", "[um]", "[um]", "[mN]", "rms [mN]", "[N]", "", "", "")]
        for name, t in self.traces.items():
            m = t.metrics
            rows.append((name, f"{m['pos_err_rms_um']:.2f}", f"{m['pos_err_max_um']:.1f}",
                         f"{m['force_err_rms_mN']:.2f}", f"{m['force_err_contact_rms_mN']:.2f}",
                         f"{m['peak_fe_N']:.3f}", str(m["saturated_steps"]),
                         str(m["adc_saturated_steps"]), str(m["steps"])))
        lines = table(rows, "lrrrrrrrr")
        if self.verdict is not None:
            tol = self.verdict.tolerance
            for name, t in self.traces.items():
                m = t.metrics

                def mark(v: float, lim: float) -> str:
                    return f"{v:g}" + (f" (> {lim:g})" if v > lim else "")
                lines.append(
                    f"{name}: overflows {mark(m['overflow_count'], tol.overflow)}, closed-loop "
                    f"position vs float max {mark(m['pos_diff_max_lsb'], tol.adc)} ADC LSB, "
                    f"open-loop force vs float max {mark(m['fm_diff_max_lsb'], tol.dac)}/"
                    f"{mark(m['fs_diff_max_lsb'], tol.dac)} DAC LSB (f_m/f_s)")
            lines.append(self.verdict.line())
        return "\n".join(lines)

    def plot(self, path: Path, force: bool = False, title: str | None = None) -> None:
        """Fig. 7 of these runs (PNG; the fixed engine with the float reference overlaid)."""
        from ..fileio import write_with
        from ..plot import fig7

        check_png(path)
        ref = None if self.reference is None else [t.run for t in self.reference.values()]
        if title is None:
            title = f"{self.engine} engine" + (" (black: float reference)" if ref else "")
        write_with(Path(path), lambda p: fig7(self.results, p, overlay=ref, title=title),
                   force=force)

    def write_traces(self, path: Path, force: bool = False) -> None:
        """The time series as CSV or NPZ (by the extension; docs/reference.md)."""
        from ..traces import write_traces

        write_traces(Path(path), self.results, force=force)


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
        return Simulation("float", {r.name: Trace.of(r) for r in pipe.float_runs(scs)})
    d = pipe.design
    nl = pipe.netlist
    if not nl.fits_int64:
        log(f"note: design {d.hash} needs {nl.max_work_bits}-bit intermediates (> 62); "
            "running the exact Python-integer engine (about 14 k steps/s)")
    fixed = pipe.fixed_runs(scs)
    ref = pipe.float_runs(scs)
    extra = compare_with_float(pipe.float_model, fixed, ref)
    traces = {r.name: Trace.of(r, extra[r.name]) for r in fixed}
    return Simulation("fixed", traces, {r.name: Trace.of(r) for r in ref},
                      judge(tol, {n: t.metrics for n, t in traces.items()}), d.hash)


def fixed_report(pipe: Pipeline, scenario: str = "all") -> Simulation:
    """The fixed-point closed loops of the scenarios against their float twins."""
    return simulate(pipe, scenario, "fixed")
