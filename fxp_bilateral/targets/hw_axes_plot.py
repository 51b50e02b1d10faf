"""The axes trade-off as a figure (``hw-report --axes-trade-off --plot``): against the number
of axis pairs, the cycles from start to done of every axis, L + (n − 1)·II, with the control
period drawn, and the LUT, FF and LUT RAM cells; one line per datapath (fully parallel, each
shared unit count). A refused combination (more axes than the period holds) is left out of
its line and named in the title of the latency panel."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .hw_report import HwReport


def _name(r: HwReport) -> str:
    return "parallel" if r.units == 0 else f"{r.units} unit" + ("s" if r.units > 1 else "")


def plot_axes_trade_off(reps: Sequence[HwReport | str], path: Path) -> None:
    """Write the PNG (module doc)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plot import save_png

    ok = [r for r in reps if isinstance(r, HwReport)]
    refused = [r for r in reps if isinstance(r, str)]
    assert ok, "an axes trade-off with no datapath"
    r0 = ok[0]
    lines: dict[str, list[HwReport]] = {}
    for r in ok:
        lines.setdefault(_name(r), []).append(r)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.5, 3.9), dpi=110)
    for k, (name, rs) in enumerate(lines.items()):
        n = [r.axes for r in rs]
        style = {"color": f"C{k}", "marker": "o", "ms": 4, "lw": 1.2}
        a1.plot(n, [r.cycles_per_start for r in rs], label=name, **style)
        for r in rs:  # each line's II above its points
            a1.annotate(f"II {r.interval}",
                        (r.axes, r.cycles_per_start), textcoords="offset points",
                        xytext=(0, 5 + 10 * k), ha="center", fontsize=7, color=f"C{k}")
        a2.plot(n, [r.lut for r in rs], ls="-", label=f"LUT, {name}", **style)
        a2.plot(n, [r.ff for r in rs], ls="--", label=f"FF, {name}", **style)
        a2.plot(n, [r.lutram for r in rs], ls=":", label=f"LUT RAM, {name}", **style)
    top = 1.35 * max(r.cycles_per_start for r in ok)
    P = r0.period_cycles
    if P <= 1.5 * top:  # the period on the scale: drawn
        top = max(top, 1.15 * P)
        a1.axhline(P, color="k", lw=1, ls="--")
        a1.annotate(f"control period: {P} cycles", (1, P), xycoords=("axes fraction", "data"),
                    xytext=(-4, 3), textcoords="offset points", ha="right", fontsize=8)
    a1.set_ylim(0, top)
    a1.set_title(f"start to done of every axis, L + (n-1)·II [cycles of "
                 f"{r0.clock_hz / 1e6:g} MHz]\n(control period {P} cycles"
                 + (f"; {len(refused)} combination(s) refused: more axes than it holds"
                    if refused else "") + ")", fontsize=9)
    a2.set_title("cells (Yosys estimate)", fontsize=9)
    a2.legend(fontsize=7, loc="center right")
    a1.legend(fontsize=7.5, loc="upper left")
    for ax in (a1, a2):
        ax.set_xlabel("master-slave axis pairs n")
        ax.set_xticks(sorted({r.axes for r in ok}))
        ax.tick_params(labelsize=7.5)
        ax.grid(True, lw=0.4, alpha=0.6)
    fig.suptitle(f"design {r0.design_hash}: one datapath serving n axis pairs "
                 f"({r0.tool.split(' (')[0]}, synth_xilinx -family {r0.family})", fontsize=9)
    save_png(fig, path)
