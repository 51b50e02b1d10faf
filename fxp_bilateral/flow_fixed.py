"""Flow stages after the float reference: fixed point, design report, vectors, code."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from .api import select_scenarios
from .codegen.writer import TARGETS_AVAILABLE, render_target
from .config import Config
from .design_report import design_report, format_design
from .fixed_run import design_for, fixed_report
from .plot import fig7
from .vectors import config_hash, record_sets, render

Log = Callable[[str], None]


def stage_fixed(cfg: Config, out: Path, log: Log) -> None:
    d = design_for(cfg)
    rep = fixed_report(cfg, select_scenarios(cfg, "all"), d)
    data = rep.to_json()
    data["design_hash"] = d.hash
    (out / "metrics_fixed.json").write_text(json.dumps(data, indent=2) + "\n")
    fig7(rep.results, out / "fig7_fixed.png", overlay=rep.reference,
         title=f"fixed-point design {d.hash} (dotted: float reference)")
    for name, m in data["scenarios"].items():
        log(f"  {name}: overflows {m['overflow_count']}, position vs float max "
            f"{m['pos_diff_max_lsb']} ADC LSB, force vs float (open loop) max "
            f"{max(m['fm_diff_max_lsb'], m['fs_diff_max_lsb'])} DAC LSB")


def stage_design(cfg: Config, out: Path, log: Log) -> None:
    rep = design_report(cfg)
    (out / "design.json").write_text(json.dumps(rep, indent=2) + "\n")
    (out / "design.txt").write_text(format_design(rep) + "\n")
    log(f"  DSP48E {rep['dsp48e_total']} of {rep['dsp48e_budget']}, overflows "
        f"{rep['overflow_count']}")


def stage_vectors(cfg: Config, out: Path, log: Log) -> None:
    d = design_for(cfg)
    files = render(cfg, d, record_sets(cfg, d, select_scenarios(cfg, "all")))
    (out / "vectors").mkdir()
    for name, data in files.items():
        (out / "vectors" / name).write_bytes(data)
    log(f"  {len(files) - 1} sets, {sum(map(len, files.values())) / 1e6:.1f} MB")


def stage_code(cfg: Config, out: Path, log: Log) -> None:
    d = design_for(cfg)
    for t in TARGETS_AVAILABLE:
        folder = out / "generated" / t
        folder.mkdir(parents=True)
        for name, data in render_target(d, config_hash(cfg), t).items():
            (folder / name).write_bytes(data)
    log(f"  generated/{{{','.join(TARGETS_AVAILABLE)}}} for design {d.hash}")


STAGES: list[tuple[str, Callable[[Config, Path, Log], None]]] = [
    ("fixed point (bit-accurate controller, closed loop)", stage_fixed),
    ("design report", stage_design),
    ("golden vectors", stage_vectors),
    ("generated code", stage_code),
]
