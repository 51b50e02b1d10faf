"""Word-length sweep: one word length for a set of nodes, every point on every scenario in one
batch of the compiled engine, judged against the tolerance.

For each word length W of the range, the chosen nodes (every data node by default: the
quantized nodes that are not I/O codes; or the nodes of ``groups`` and ``nodes``) get WL = W
with their IWL derived from the float ranges of the scenarios plus the config's margin bits,
keeping their rounding and overflow modes; every other node keeps the config's type. A point
whose design the tool refuses (e.g. an intermediate over 128 bits) is reported as refused.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import UserError
from ..fixedpoint.design import Design, resolve_design
from ..fixedpoint.tables import merge_types
from ..netlist.dsp import dsp48e_total
from ..netlist.lowering import lower
from ..params import Scenario
from ..run import Run
from ..tolerance import Tolerance, largest_judged, tolerance_spec
from .evaluate import DesignFigures, Progress, evaluate


def parse_wl_range(spec: str) -> list[int]:
    """``A:B`` or ``A:B:STEP`` (inclusive) → word lengths in 1..64; UserError otherwise."""
    parts = spec.split(":")
    try:
        nums = [int(p) for p in parts]
    except ValueError:
        raise UserError(f"--wl {spec}: give A:B or A:B:STEP with integers (e.g. 12:32)") from None
    if len(nums) not in (2, 3):
        raise UserError(f"--wl {spec}: give A:B or A:B:STEP (e.g. 12:32:2)")
    a, b = nums[0], nums[1]
    step = nums[2] if len(nums) == 3 else 1
    if not (1 <= a <= 64 and 1 <= b <= 64) or a > b or step < 1:
        raise UserError(f"--wl {spec}: need 1 <= A <= B <= 64 and STEP >= 1")
    return list(range(a, b + 1, step))


def data_nodes(pipe: Run, groups: Sequence[str] = (), nodes: Sequence[str] = ()
               ) -> list[str]:
    """The nodes a sweep varies: every data node, or those of the groups and names given."""
    g = pipe.graph
    data = [n.name for n in g if n.quantizes and n.io is None]
    if not groups and not nodes:
        return data
    known_groups = sorted({n.group for n in g if n.name in data})
    for gr in groups:
        if gr not in known_groups:
            raise UserError(f"--group {gr}: unknown group; choose one of: "
                            f"{', '.join(known_groups)}")
    for nm in nodes:
        if nm not in data:
            raise UserError(f"--node {nm}: not a data node; choose one of: {', '.join(data)}")
    return [n for n in data if g[n].group in groups or n in nodes]


def design_with(pipe: Run, wl_of: dict[str, int], label: str) -> Design | str:
    """The config's design with the given nodes at the given WLs (IWL from the ranges), or
    the one-line reason it is refused."""
    table = merge_types(pipe.cfg.types, {"nodes": {n: {"wl": w} for n, w in wl_of.items()}})
    try:
        d = resolve_design(pipe.graph, table, pipe.cfg.source,
                           float_ranges=lambda: pipe.float_ranges, name=label)
        lower(d)  # validate the widths
        return d
    except UserError as e:
        return str(e)


@dataclass(frozen=True)
class SweepPoint:
    wl: int
    refused: str | None
    figures: DesignFigures | None
    dsp48e: int | None
    meets: bool

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"wl": self.wl, "meets_tolerance": self.meets,
                               "dsp48e": self.dsp48e}
        if self.refused is not None:
            out["refused"] = self.refused
            return out
        assert self.figures is not None
        out["pos_diff_max_lsb"] = self.figures.pos_diff_max_lsb
        out["force_diff_max_lsb"] = self.figures.force_diff_max_lsb
        out["overflow_count"] = self.figures.overflow_count
        out["scenarios"] = self.figures.scenarios_json()
        return out


@dataclass(frozen=True)
class SweepResult:
    nodes: tuple[str, ...]
    tolerance: Tolerance
    scenarios: tuple[str, ...]
    points: tuple[SweepPoint, ...]

    @property
    def smallest_wl(self) -> int | None:
        """The smallest WL meeting the tolerance (and every larger swept WL meets it too)."""
        return self.smallest_meeting()

    def smallest_meeting(self, skip_refused: bool = False) -> int | None:
        """:attr:`smallest_wl`; ``skip_refused``: refused points are passed over, not
        counted as failing."""
        best = None
        for p in reversed(self.points):
            if skip_refused and p.refused is not None:
                continue
            if not p.meets:
                break
            best = p.wl
        return best

    def to_json(self) -> dict[str, Any]:
        t = self.tolerance
        return {"nodes": list(self.nodes), "scenarios": list(self.scenarios),
                "tolerance": {"adc": t.adc, "dac": t.dac, "overflow": t.overflow,
                              "figures": t.figures, "beyond": t.beyond},
                "smallest_wl": self.smallest_wl, "points": [p.to_json() for p in self.points]}

    def table(self) -> str:
        head = (f"{'WL':>3s} {'position':>9s} {'force':>7s} {'ovf':>8s} {'DSP48E':>6s}  "
                + "  ".join(f"{s:>12s}" for s in self.scenarios) + "  verdict")
        lines = [head, f"{'':3s} {'[ADC LSB]':>9s} {'[DAC]':>7s} {'':8s} {'':6s}  "
                 + "  ".join(f"{'pos/force':>12s}" for _ in self.scenarios)]
        for p in self.points:
            if p.figures is None:
                lines.append(f"{p.wl:3d} refused: {p.refused}")
                continue
            f = p.figures
            per = "  ".join(f"{f'{r.pos_diff_max_lsb}/{r.force_diff_max_lsb}':>12s}"
                            for r in f.by_scenario)
            lines.append(f"{p.wl:3d} {f.pos_diff_max_lsb:9d} {f.force_diff_max_lsb:7d} "
                         f"{f.overflow_count:8d} {p.dsp48e:6d}  {per}  "
                         f"{'meets' if p.meets else '-'}")
        t = self.tolerance
        sw = self.smallest_wl
        lines.append(f"tolerance {tolerance_spec(t)}: "
                     + (f"smallest WL meeting it: {sw}" if sw is not None else
                        "no swept WL meets it (from there on)"))
        return "\n".join(lines)

    def csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["wl", "scenario", "pos_diff_max_lsb", "pos_diff_rms_lsb",
                    "fm_diff_max_lsb", "fs_diff_max_lsb", "fm_diff_rms_lsb",
                    "fs_diff_rms_lsb", "overflow_count", "pos_err_rms_um",
                    "force_err_contact_rms_mN", "dsp48e", "meets_tolerance", "refused",
                    "force_err_rms_mN", "pos_beyond_steps", "force_beyond_steps"])
        for p in self.points:
            if p.figures is None:
                w.writerow([p.wl, "", "", "", "", "", "", "", "", "", "", "", False,
                            p.refused, "", "", ""])
                continue
            n_axes = len(p.figures.runs) // max(1, len(self.scenarios))
            for r in p.figures.runs:
                w.writerow([p.wl, r.scenario if n_axes == 1 else f"{r.scenario}/axis{r.axis}",
                            r.pos_diff_max_lsb, r.pos_diff_rms_lsb,
                            r.fm_diff_max_lsb, r.fs_diff_max_lsb, r.fm_diff_rms_lsb,
                            r.fs_diff_rms_lsb, r.overflow_count, r.pos_err_rms_um,
                            r.force_err_contact_rms_mN, p.dsp48e, p.meets, "",
                            r.force_err_rms_mN, r.pos_beyond_steps, r.force_beyond_steps])
        return buf.getvalue()

    def plot(self, path: Path) -> None:
        """Position and force differences against WL (log scale), one line per scenario, the
        tolerance dashed, overflowing points marked."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator

        from ..plot import save_png

        fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.9), dpi=110)
        ok = [p for p in self.points if p.figures is not None]
        for ax, what, lim, unit in ((axes[0], "pos", self.tolerance.adc, "ADC LSB, closed loop"),
                                    (axes[1], "force", self.tolerance.dac,
                                     "DAC LSB, open loop")):
            for j, sc in enumerate(self.scenarios):
                xs, ys, bad = [], [], []
                for p in ok:
                    assert p.figures is not None
                    r = p.figures.by_scenario[j]
                    v = r.pos_diff_max_lsb if what == "pos" else r.force_diff_max_lsb
                    xs.append(p.wl)
                    ys.append(max(v, 0.5))  # 0 on a log axis: drawn at 0.5
                    if r.overflow_count:
                        bad.append((p.wl, max(v, 0.5)))
                ax.plot(xs, ys, "o-", ms=3.5, lw=1.2, color=f"C{j}", label=sc)
                if bad:
                    ax.plot(*zip(*bad, strict=True), "x", color="k", ms=7, mew=1.5,
                            label="overflows" if j == 0 else None)
            if largest_judged(self.tolerance):  # figures/beyond do not judge the maxima
                ax.axhline(max(lim, 0.5), color="C3", ls="--", lw=1, label=f"tolerance {lim:g}")
            ax.set_yscale("log")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_xlabel("word length WL [bits]")
            ax.set_ylabel(f"max |fixed - float| [{unit}]")
            ax.grid(True, which="both", lw=0.4, alpha=0.5)
            ax.legend(fontsize=7)
        sw = self.smallest_wl
        fig.suptitle(f"word-length sweep of {len(self.nodes)} nodes" +
                     (f": smallest WL meeting the tolerance {sw}" if sw else ""), fontsize=10)
        save_png(fig, path)


def sweep(pipe: Run, wls: Sequence[int], nodes: Sequence[str],
          scenarios: Sequence[Scenario], tolerance: Tolerance, jobs: int = 1,
          scheduler: str | None = None, progress: Progress | None = None,
          stop_early: bool = False) -> SweepResult:
    """Every WL on every scenario: one batch (module doc). ``stop_early``: a run stops once
    it exceeds the tolerance (the verdicts stay; a failing point's figures are partial)."""
    made = [design_with(pipe, {n: w for n in nodes}, f"wl{w}") for w in wls]
    designs = [d for d in made if isinstance(d, Design)]
    figs = iter(evaluate(pipe, designs, scenarios, jobs, scheduler, progress,
                         stop_beyond=tolerance if stop_early else None, counted=tolerance))
    points = []
    for w, d in zip(wls, made, strict=True):
        if isinstance(d, str):
            points.append(SweepPoint(w, d, None, None, False))
            continue
        f = next(figs)
        points.append(SweepPoint(w, None, f, dsp48e_total(
            lower(d), pipe.cfg.params.hardware.const_mult), f.meets(tolerance)))
    return SweepResult(tuple(nodes), tolerance, tuple(s.name for s in scenarios),
                       tuple(points))

