"""The main job: ``fxp-bilateral flow`` builds its output folder as a whole.

Contents (``build/`` by default, replaced as a whole on each run, never generated/ or
vectors/): the float reference metrics of all scenarios and the Fig. 7 figure, the fixed-point
report, the design report, golden vectors and the generated code of the configured design.
Every stage reads one :class:`~fxp_bilateral.pipeline.Pipeline`: the design is resolved once and
the closed loops run once.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from .api import SimulationReport, fixed_report
from .config import config_to_toml
from .fileio import replace_dir
from .fixedpoint.report import design_report, format_design
from .pipeline import Pipeline
from .plot import fig7
from .targets.vectors import render, sets_from_runs
from .targets.writer import render_target, target_names

Log = Callable[[str], None]


def stage_float(pipe: Pipeline, out: Path, log: Log) -> None:
    (out / "config.toml").write_text(config_to_toml(pipe.cfg, header=(
        "the configuration this flow ran with (defaults merged with --config)")))
    res = pipe.float_runs()
    (out / "metrics_float.json").write_text(
        json.dumps(SimulationReport("float", res).to_json(), indent=2) + "\n")
    fig7(res, out / "fig7.png", title="float reference (master solid, slave dashed)")
    log(f"  {len(res)} scenarios; wrote metrics_float.json, fig7.png")


def stage_fixed(pipe: Pipeline, out: Path, log: Log) -> None:
    d = pipe.design
    rep = fixed_report(pipe)
    data = rep.to_json()
    data["design_hash"] = d.hash
    (out / "metrics_fixed.json").write_text(json.dumps(data, indent=2) + "\n")
    fig7(rep.results, out / "fig7_fixed.png", overlay=rep.reference,
         title=f"fixed-point design {d.hash} (dotted: float reference)")
    for name, m in data["scenarios"].items():
        log(f"  {name}: overflows {m['overflow_count']}, position vs float max "
            f"{m['pos_diff_max_lsb']} ADC LSB, force vs float (open loop) max "
            f"{max(m['fm_diff_max_lsb'], m['fs_diff_max_lsb'])} DAC LSB")


def stage_design(pipe: Pipeline, out: Path, log: Log) -> None:
    rep = design_report(pipe)
    (out / "design.json").write_text(json.dumps(rep, indent=2) + "\n")
    (out / "design.txt").write_text(format_design(rep) + "\n")
    log(f"  DSP48E {rep['dsp48e_total']} of {rep['dsp48e_budget']}, overflows "
        f"{rep['overflow_count']}")


def stage_vectors(pipe: Pipeline, out: Path, log: Log) -> None:
    sets = sets_from_runs(pipe.cfg, pipe.design, pipe.fixed_runs())
    files = render(pipe.cfg, pipe.design, pipe.float_model, sets)
    (out / "vectors").mkdir()
    for name, data in files.items():
        (out / "vectors" / name).write_bytes(data)
    log(f"  {len(files) - 1} sets, {sum(map(len, files.values())) / 1e6:.1f} MB")


def stage_code(pipe: Pipeline, out: Path, log: Log) -> None:
    names = target_names()
    for t in names:
        folder = out / "generated" / t
        folder.mkdir(parents=True)
        for name, data in render_target(pipe.netlist, pipe.target_options, t).items():
            (folder / name).write_bytes(data)
    log(f"  generated/{{{','.join(names)}}} for design {pipe.design.hash}")


STAGES: list[tuple[str, Callable[[Pipeline, Path, Log], None]]] = [
    ("float reference (closed loop)", stage_float),
    ("fixed point (bit-accurate controller, closed loop)", stage_fixed),
    ("design report", stage_design),
    ("golden vectors", stage_vectors),
    ("generated code", stage_code),
]


def run_flow(pipe: Pipeline, out: Path, force: bool = False,
             log: Log = lambda s: None, verify: bool = False) -> bool:
    """Build ``out``; returns False when ``verify`` found a mismatch (the report is kept)."""
    status = {"ok": True}

    def build(tmp: Path) -> None:
        for name, stage in STAGES:
            log(f"{name} ...")
            stage(pipe, tmp, log)
        if verify:
            from .targets.verify import verify as run_verify

            log("verification of the generated code on the vectors ...")
            checks = run_verify(pipe, target_names(), tmp / "vectors",
                                code_dir=tmp / "generated", sanitize=True)
            (tmp / "verify.json").write_text(json.dumps(
                {"passed": all(c.passed for c in checks),
                 "results": [c.to_json() for c in checks]}, indent=2) + "\n")
            for c in checks:
                log(f"  {'pass' if c.passed else 'FAIL'} {c.target} {c.tool} {c.vector_set} "
                    f"{c.steps} steps")
            status["ok"] = all(c.passed for c in checks)

    replace_dir(out, build, force=force)
    return status["ok"]
