"""The typed public API behind the CLI: select scenarios, run the engines, collect metrics."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .config import Config
from .errors import UserError
from .metrics import scenario_metrics
from .params import Scenario
from .sim import FloatController, Run, RunResult, simulate


def select_scenarios(cfg: Config, name: str = "all") -> list[Scenario]:
    """``all`` or one scenario by name (UserError naming the valid ones)."""
    p = cfg.params
    if name == "all":
        return list(p.scenarios)
    try:
        return [p.scenario(name)]
    except KeyError:
        raise UserError(
            f"unknown scenario '{name}'; choose one of: {', '.join(p.scenario_names)}, all"
        ) from None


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


def run_float(cfg: Config, scenarios: Sequence[Scenario], record: bool = True,
              nsub: int = 2, track_ranges: bool = False) -> list[RunResult]:
    """The float reference in closed loop for each scenario (one batched kernel call)."""
    model = FloatController.from_params(cfg.params)
    return simulate([Run(cfg.params, s, model) for s in scenarios], record=record, nsub=nsub,
                    track_ranges=track_ranges)


def simulate_report(cfg: Config, scenario: str = "all", engine: str = "float",
                    log: Callable[[str], None] = lambda s: None) -> SimulationReport:
    scs = select_scenarios(cfg, scenario)
    if engine == "float":
        return SimulationReport("float", run_float(cfg, scs))
    if engine == "fixed":
        from .fixed_run import design_for, fixed_report

        d = design_for(cfg)
        if not d.exact_int64:
            log(f"note: design {d.hash} needs {d.max_exact_bits}-bit intermediates (> 62); "
                "running the exact Python-integer engine (about 14 k steps/s)")
        return fixed_report(cfg, scs, d)
    raise UserError(f"unknown engine '{engine}'; choose float or fixed")
