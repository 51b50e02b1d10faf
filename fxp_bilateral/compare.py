"""Controllers side by side: the same scenarios, each controller's default design, one table
and one Fig. 7-style figure (``fxp-bilateral compare``, and the main job).

Every controller runs through its own :class:`~fxp_bilateral.run.Run` (same config,
``[controller] name`` replaced), so each gets its own default design (its design rules, IWLs
from its own float ranges); the figures compared are those of the fixed-point closed loop —
the controller that will run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .engines.sim import RunResult
from .errors import UserError
from .metrics import scenario_metrics, worst_axis
from .netlist.dsp import dsp48e_total
from .run import Run

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: (line style, width) per controller of the figure: the first drawn widest, under the others
LINE_STYLES = (("-", 2.6), (":", 1.6), ("--", 1.2), ("-.", 1.0))
#: metrics of the table: (key of scenario_metrics, column title, format)
COLUMNS = (("pos_err_rms_um", "e_x rms um", "{:9.2f}"), ("pos_err_max_um", "e_x max um", "{:9.1f}"),
           ("force_err_contact_rms_mN", "e_f cont rms mN", "{:15.2f}"),
           ("force_err_contact_max_mN", "e_f cont max mN", "{:15.1f}"),
           ("peak_fh_N", "peak f_h N", "{:10.3f}"), ("peak_fe_N", "peak f_e N", "{:10.3f}"),
           ("peak_fm_N", "peak f_m N", "{:10.3f}"), ("peak_fs_N", "peak f_s N", "{:10.3f}"))


@dataclass(frozen=True)
class ControllerRuns:
    """One controller: its design's figures and its fixed-point closed loops."""

    name: str
    title: str
    design_hash: str
    dsp48e: int  #: the netlist's DSP48E estimate (parallel datapath)
    data_wl: tuple[int, int]  #: min, max word length of the data nodes
    const_wl: tuple[int, int]  #: min, max word length of the constants
    total_bits: int  #: sum of the word lengths of all typed nodes
    nodes: int  #: operation nodes of the graph
    runs: tuple[RunResult, ...]

    @property
    def label(self) -> str:
        """How figures name it: a built-in by its name, a module by its TITLE (never its
        path)."""
        from .controllers import BUILTIN

        return self.name if self.name in BUILTIN else self.title

    def to_json(self) -> dict[str, Any]:
        return {
            "title": self.title, "design_hash": self.design_hash, "dsp48e": self.dsp48e,
            "data_wl": list(self.data_wl), "const_wl": list(self.const_wl),
            "total_bits": self.total_bits, "nodes": self.nodes,
            "scenarios": {name: self.metrics(name, axes=True) for name in self.names},
        }

    @property
    def names(self) -> list[str]:
        """The scenarios, in order (several axes: each run once per axis)."""
        return list(dict.fromkeys(r.name for r in self.runs))

    def first(self, name: str) -> RunResult:
        """A scenario's run (several axes: axis 0's)."""
        return next(r for r in self.runs if r.name == name)

    def metrics(self, name: str, axes: bool = False) -> dict[str, Any]:
        """A scenario's metrics; several axes: each figure's worst axis, and with ``axes``
        each axis's own under ``axes``."""
        per = [_rounded(scenario_metrics(r)) for r in self.runs if r.name == name]
        if len(per) == 1:
            return per[0]
        out = worst_axis(per)
        if axes:
            out["axes"] = per
        return out


def _rounded(m: dict[str, Any]) -> dict[str, Any]:
    return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in m.items()}


def controller_runs(pipe: Run, scenarios: Sequence[str] | None = None) -> ControllerRuns:
    d = pipe.design
    g = pipe.graph
    data = [d.fx(n.name).wl for n in g if n.quantizes and n.io is None]
    consts = [d.fx(n.name).wl for n in g.consts]
    total = sum(d.fx(n.name).wl for n in g if d.typed(n.name))
    scs = pipe.scenarios if scenarios is None else [pipe.cfg.params.scenario(s)
                                                    for s in scenarios]
    return ControllerRuns(
        pipe.cfg.params.controller.name, g.title, d.hash,
        dsp48e_total(pipe.netlist, pipe.cfg.params.hardware.const_mult),
        (min(data), max(data)) if data else (0, 0),
        (min(consts), max(consts)) if consts else (0, 0), total,
        sum(1 for n in g if n.quantizes), tuple(pipe.fixed_runs(scs)))


@dataclass(frozen=True)
class Comparison:
    controllers: tuple[ControllerRuns, ...]
    #: (controller, why) of each controller this configuration could not run
    left_out: tuple[tuple[str, str], ...] = ()

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"controllers": {c.name: c.to_json() for c in self.controllers}}
        if self.left_out:
            out["left_out"] = dict(self.left_out)
        return out

    def table(self) -> str:
        """Per scenario, one row per controller; then the designs."""
        w = max(10, *(len(c.name) for c in self.controllers))
        head = f"{'scenario':8s} {'controller':{w}s} " + " ".join(t for _, t, _ in COLUMNS)
        lines = [head]
        names = self.controllers[0].names
        for sc in names:
            for c in self.controllers:
                m = c.metrics(sc)
                cells = " ".join(f.format(m[key]) for key, _, f in COLUMNS)
                lines.append(f"{sc:8s} {c.name:{w}s} {cells}")
        lines.append("")
        lines.append(f"{'controller':{w}s} {'design':16s} {'DSP48E':>6s} {'nodes':>5s} "
                     f"{'data WL':>7s} {'const WL':>8s} {'bits':>5s}  title")
        for c in self.controllers:
            lines.append(f"{c.name:{w}s} {c.design_hash:16s} {c.dsp48e:6d} {c.nodes:5d} "
                         f"{c.data_wl[0]:3d}-{c.data_wl[1]:<3d} {c.const_wl[0]:4d}-"
                         f"{c.const_wl[1]:<3d} {c.total_bits:5d}  {c.title}")
        lines += [f"left out: {name}: {why}" for name, why in self.left_out]
        return "\n".join(lines)

    def plot(self, path: Path) -> None:
        from .plot import save_png

        save_png(self.figure(), path)

    def figure(self) -> Figure:
        """Fig. 7 layout: positions (row 1) and forces (row 2) per scenario, master and slave
        in Fig. 7's colours, one line style per controller (the first widest, so that
        coinciding curves all show); row 3 the position error x_m − x_s in µm."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = self.controllers[0].names
        runs0 = [self.controllers[0].first(n) for n in names]
        cols = len(runs0)
        several = len(self.controllers[0].runs) > cols  # several axes: axis 0 drawn
        fig, axes = plt.subplots(3, cols, figsize=(4.0 * cols + 2.8, 8.0), squeeze=False,
                                 sharex="col", dpi=110)
        fig.patch.set_facecolor("white")
        for k in range(cols):
            ax_x, ax_f, ax_e = axes[0, k], axes[1, k], axes[2, k]
            for ci, c in enumerate(self.controllers):
                r = c.first(names[k])
                assert r.phys is not None
                t = np.arange(r.steps) * r.run.params.controller.Ts
                ls, lw = LINE_STYLES[ci % len(LINE_STYLES)]
                name = c.label
                ax_x.plot(t, 1e3 * r.phys[:, 0], ls, color="C0", lw=lw, label=f"x_m {name}")
                ax_x.plot(t, 1e3 * r.phys[:, 1], ls, color="C3", lw=lw, label=f"x_s {name}")
                ax_f.plot(t, r.phys[:, 2], ls, color="C0", lw=lw, label=f"f_h {name}")
                ax_f.plot(t, r.phys[:, 3], ls, color="C3", lw=lw, label=f"f_e {name}")
                ax_e.plot(t, 1e6 * (r.phys[:, 0] - r.phys[:, 1]), ls, color=f"C{ci + 4}",
                          lw=lw, label=f"x_m − x_s {name}")
            sc = runs0[k].run.scenario
            if sc.x_w is not None:
                ax_x.axhline(1e3 * sc.x_w, color="0.6", lw=0.8, ls="-.", label="wall x_w")
            ax_x.set_title(f"({'abcdefghijklmnopqrstuvwxyz'[k % 26]}) {sc.name}"
                           + (", axis 0" if several else ""))
            ax_x.set_ylabel("position [mm]")
            ax_f.set_ylabel("force [N]")
            ax_e.set_ylabel("x_m − x_s [µm]")
            ax_e.set_xlabel("time [s]")
            for ax in axes[:, k]:
                ax.grid(True, lw=0.4, alpha=0.6)
        for row in range(3):
            handles: dict[str, object] = {}
            for k in range(cols):
                for h, lab in zip(*axes[row, k].get_legend_handles_labels(), strict=True):
                    handles.setdefault(lab, h)
            axes[row, -1].legend(list(handles.values()), list(handles), fontsize=7,
                                 loc="upper left", bbox_to_anchor=(1.02, 1.0),
                                 borderaxespad=0.0)
        fig.suptitle("controllers side by side, fixed-point closed loop (master blue, slave "
                     "red; one line style per controller)", fontsize=10)
        fig.tight_layout()
        return fig


def compare_pipelines(pipes: Sequence[Run], scenario: str = "all") -> Comparison:
    """The comparison of these pipelines (their runs are reused where already made)."""
    scs = [s.name for s in pipes[0].select(scenario)]
    return Comparison(tuple(controller_runs(p, scs) for p in pipes))


def compare_controllers(pipe: Run, controllers: Sequence[str] = ("smc", "4ch"),
                        scenario: str = "all") -> Comparison:
    """The controllers side by side on the pipeline's configuration, each with its own
    default design, fixed point, closed loop (the pipeline's own runs are reused)."""
    names = [c.strip() for c in controllers if c.strip()]
    if not names:
        raise UserError("--controllers: give at least one controller, e.g. smc,4ch")
    if len(set(names)) != len(names):
        raise UserError(f"--controllers: {','.join(names)} names a controller twice")
    own = pipe.cfg.params.controller.name
    return compare_pipelines([pipe if n == own else pipe.for_controller(n) for n in names],
                             scenario)
