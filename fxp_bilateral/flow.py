"""The main job: ``fxp-bilateral flow`` builds its output folder as a whole (SPEC §7).

Contents (``build/`` by default, replaced as a whole on each run, never generated/ or
vectors/): the float reference metrics of all scenarios, the Fig. 7 figure, and — when the
fixed-point design and the generators are available — the fixed-point report, golden vectors
and generated code of the configured design.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from .api import SimulationReport, run_float, select_scenarios
from .config import Config, config_to_toml
from .fileio import replace_dir
from .plot import fig7

#: extra flow stages registered by later modules: (name, function(cfg, out_dir, log))
Stage = Callable[[Config, Path, Callable[[str], None]], None]


def _stages() -> list[tuple[str, Stage]]:
    stages: list[tuple[str, Stage]] = []
    try:
        from .flow_fixed import STAGES
    except ModuleNotFoundError as e:
        if e.name != "fxp_bilateral.flow_fixed":
            raise
        return stages
    stages.extend(STAGES)
    return stages


def run_flow(cfg: Config, out: Path, force: bool = False,
             log: Callable[[str], None] = lambda s: None) -> None:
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
        for name, stage in _stages():
            log(f"{name} ...")
            stage(cfg, tmp, log)

    replace_dir(out, build, force=force)
