"""The main job's result: every stage's typed result, from which its files are written."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..analysis.report import Analysis
from ..compare import Comparison
from ..targets.hw_report import HwReport
from ..targets.pnr import PnrReport
from ..tolerance import Verdict
from .codegen import Generated, Vectors, Verification
from .design_report import DesignReport
from .simulation import Simulation


@dataclass(frozen=True)
class FlowResult:
    """Every stage's result; the files of the output folder are written from these."""

    out: Path
    config_toml: str  #: config.toml: the configuration the flow ran with
    float_sim: Simulation  #: metrics_float.json, fig7.png
    fixed_sim: Simulation  #: metrics_fixed.json, fig7_fixed.png (and the verdict)
    design: DesignReport  #: design.json, design.txt
    analysis: Analysis | None  #: analysis.json, stiffness_map.png, transparency.png
    comparison: Comparison  #: compare.json, compare.txt, compare.png
    vectors: Vectors  #: vectors/
    generated: Generated  #: generated/<target>/
    hw: HwReport | None  #: hw_report.json, hw_report.txt (None: no Yosys)
    verification: Verification | None  #: verify.json (None: not asked for)
    notes: tuple[str, ...]  #: stages skipped and warnings, one line each
    summary: str  #: summary.txt: the verdict line, the targets table, the closing lines
    pnr: PnrReport | None = None  #: hw_pnr.json, hw_pnr.txt (None: nextpnr-ecp5 not found,
    #: FXPB_NO_PNR set, or place and route failed)
    #: every axis's analysis, axis 0 (``analysis``) first; empty when the analysis was skipped
    analyses: tuple[Analysis, ...] = ()

    @property
    def verdict(self) -> Verdict:
        assert self.fixed_sim.verdict is not None
        return self.fixed_sim.verdict

    @property
    def ok(self) -> bool:
        """False when the verification found a mismatch (the outputs are kept)."""
        return self.verification is None or self.verification.passed

    @property
    def files(self) -> list[str]:
        """Every file of the output folder, relative to it, sorted."""
        return sorted(str(p.relative_to(self.out)) for p in self.out.rglob("*")
                      if p.is_file() and not p.name.startswith("."))
