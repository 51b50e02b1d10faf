"""The typed public API behind ``simulate``: run the engines on a pipeline, collect metrics."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .engines.compare import compare_with_float
from .engines.sim import RunResult
from .errors import UserError
from .metrics import scenario_metrics
from .pipeline import Pipeline


@dataclass(frozen=True)
class SimulationReport:
    """Results of one engine over some scenarios (and, for fixed, its float twins)."""

    engine: str
    results: list[RunResult]
    reference: list[RunResult] | None = None  #: float runs of the same scenarios (fixed)
    extra: dict[str, dict[str, Any]] | None = None  #: per-scenario fixed-vs-float figures

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for r in self.results:
            m = scenario_metrics(r)
            if self.extra and r.name in self.extra:
                m.update(self.extra[r.name])
            out[r.name] = m
        return {"engine": self.engine, "scenarios": out}


def fixed_report(pipe: Pipeline, scenario: str = "all") -> SimulationReport:
    """The fixed-point closed loops of the scenarios against their float twins."""
    scs = pipe.select(scenario)
    fixed = pipe.fixed_runs(scs)
    ref = pipe.float_runs(scs)
    return SimulationReport("fixed", fixed, reference=ref,
                            extra=compare_with_float(pipe.float_model, fixed, ref))


def simulate_report(pipe: Pipeline, scenario: str = "all", engine: str = "float",
                    log: Callable[[str], None] = lambda s: None) -> SimulationReport:
    if engine == "float":
        return SimulationReport("float", pipe.float_runs(pipe.select(scenario)))
    if engine == "fixed":
        pipe.select(scenario)  # a bad name fails before any work
        d = pipe.design
        nl = pipe.netlist
        if not nl.fits_int64:
            log(f"note: design {d.hash} needs {nl.max_work_bits}-bit intermediates (> 62); "
                "running the exact Python-integer engine (about 14 k steps/s)")
        return fixed_report(pipe, scenario)
    raise UserError(f"unknown engine '{engine}'; choose float or fixed")
