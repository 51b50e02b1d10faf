"""The main job: ``fxp-bilateral flow`` builds its output folder as a whole (SPEC §7).

Contents (``build/`` by default, replaced as a whole on each run, never generated/ or
vectors/): the float reference metrics of all scenarios, the Fig. 7 figure, the fixed-point
report, the design report, golden vectors and generated code of the configured design.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from .api import SimulationReport, run_float, select_scenarios
from .config import Config, config_to_toml
from .fileio import replace_dir
from .fixed_run import design_for
from .flow_fixed import STAGES, FlowState
from .plot import fig7


def run_flow(cfg: Config, out: Path, force: bool = False,
             log: Callable[[str], None] = lambda s: None, verify: bool = False) -> bool:
    """Build ``out``; returns False when ``verify`` found a mismatch (the report is kept)."""
    status = {"ok": True}

    def build(tmp: Path) -> None:
        (tmp / "config.toml").write_text(config_to_toml(cfg, header=(
            "the configuration this flow ran with (defaults merged with --config)")))
        scs = select_scenarios(cfg, "all")
        log(f"float reference: {len(scs)} scenarios")
        res = run_float(cfg, scs)
        rep = SimulationReport("float", res)
        (tmp / "metrics_float.json").write_text(
            json.dumps(rep.to_json(), indent=2) + "\n")
        fig7(res, tmp / "fig7.png", title="float reference (master solid, slave dashed)")
        log("wrote metrics_float.json, fig7.png")
        state = FlowState(cfg, design_for(cfg), res)
        for name, stage in STAGES:
            log(f"{name} ...")
            stage(state, tmp, log)
        if verify:
            from .codegen.writer import TARGETS_AVAILABLE
            from .verify import verify as run_verify

            log("verification of the generated code on the vectors ...")
            checks = run_verify(cfg, list(TARGETS_AVAILABLE), tmp / "vectors",
                                code_dir=tmp / "generated", sanitize=True)
            (tmp / "verify.json").write_text(json.dumps(
                {"passed": all(c.passed for c in checks),
                 "results": [c.to_json() for c in checks]}, indent=2) + "\n")
            for c in checks:
                log(f"  {'pass' if c.passed else 'FAIL'} {c.target} {c.vector_set} "
                    f"{c.steps} steps")
            status["ok"] = all(c.passed for c in checks)

    replace_dir(out, build, force=force)
    return status["ok"]
