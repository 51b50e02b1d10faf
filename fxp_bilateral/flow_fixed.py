"""Flow stages after the float reference: fixed point, design report, vectors, code.

The stages share one :class:`FlowState`: the design is resolved once, the float runs of the
reference stage and the fixed runs of the fixed-point stage are reused by the later stages.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .api import SimulationReport
from .codegen.writer import TARGETS_AVAILABLE, render_target
from .config import Config
from .design import Design
from .design_report import design_report, format_design
from .fixed_run import fixed_report
from .plot import fig7
from .sim import RunResult
from .vectors import config_hash, render, sets_from_runs

Log = Callable[[str], None]


@dataclass
class FlowState:
    cfg: Config
    design: Design
    float_runs: list[RunResult]  #: recorded float closed loops of every scenario
    fixed: SimulationReport | None = field(default=None)  #: set by stage_fixed


def stage_fixed(st: FlowState, out: Path, log: Log) -> None:
    d = st.design
    rep = fixed_report(st.cfg, [r.run.scenario for r in st.float_runs], d,
                       reference=st.float_runs)
    st.fixed = rep
    data = rep.to_json()
    data["design_hash"] = d.hash
    (out / "metrics_fixed.json").write_text(json.dumps(data, indent=2) + "\n")
    fig7(rep.results, out / "fig7_fixed.png", overlay=rep.reference,
         title=f"fixed-point design {d.hash} (dotted: float reference)")
    for name, m in data["scenarios"].items():
        log(f"  {name}: overflows {m['overflow_count']}, position vs float max "
            f"{m['pos_diff_max_lsb']} ADC LSB, force vs float (open loop) max "
            f"{max(m['fm_diff_max_lsb'], m['fs_diff_max_lsb'])} DAC LSB")


def stage_design(st: FlowState, out: Path, log: Log) -> None:
    rep = design_report(st.cfg, st.design)
    (out / "design.json").write_text(json.dumps(rep, indent=2) + "\n")
    (out / "design.txt").write_text(format_design(rep) + "\n")
    log(f"  DSP48E {rep['dsp48e_total']} of {rep['dsp48e_budget']}, overflows "
        f"{rep['overflow_count']}")


def stage_vectors(st: FlowState, out: Path, log: Log) -> None:
    assert st.fixed is not None, "the fixed-point stage runs first"
    sets = sets_from_runs(st.cfg, st.design, st.fixed.results)
    files = render(st.cfg, st.design, sets)
    (out / "vectors").mkdir()
    for name, data in files.items():
        (out / "vectors" / name).write_bytes(data)
    log(f"  {len(files) - 1} sets, {sum(map(len, files.values())) / 1e6:.1f} MB")


def stage_code(st: FlowState, out: Path, log: Log) -> None:
    for t in TARGETS_AVAILABLE:
        folder = out / "generated" / t
        folder.mkdir(parents=True)
        for name, data in render_target(st.design, config_hash(st.cfg), t).items():
            (folder / name).write_bytes(data)
    log(f"  generated/{{{','.join(TARGETS_AVAILABLE)}}} for design {st.design.hash}")


STAGES: list[tuple[str, Callable[[FlowState, Path, Log], None]]] = [
    ("fixed point (bit-accurate controller, closed loop)", stage_fixed),
    ("design report", stage_design),
    ("golden vectors", stage_vectors),
    ("generated code", stage_code),
]
