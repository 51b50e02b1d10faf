"""Fig. 7-style figure: positions and forces, master solid, slave dashed, one column per
scenario (paper §4); several axis pairs a grid, a column per scenario and a block of rows
per axis, at most 2400 px wide, and beyond three axes one page (PNG) per group of three
(:func:`fig7_pages`). Optionally overlays a second engine's run (fixed vs float)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .engines.sim import Arithmetic, RunResult

#: the widest figure [in] (2400 px at 110 dpi): more scenarios make narrower columns
MAX_WIDTH_IN = 2400 / 110
#: axes on one page of a multi-axis figure (more: one PNG per group, :func:`fig7_pages`)
AXES_PER_PAGE = 3


def fig7_pages(path: Path, results: Sequence[RunResult],
               overlay: Sequence[RunResult] | None = None
               ) -> list[tuple[Path, list[RunResult], list[RunResult] | None, str]]:
    """The pages of a Fig. 7 of these runs: (file, runs, overlay runs, page label) per page.
    Up to :data:`AXES_PER_PAGE` axes: one page, ``path``; beyond, axes 0–2 go to ``path``
    and each further group of three to ``STEM_axesA-B.png`` beside it."""
    n_axes = 1 + max((r.axis for r in results), default=0)
    if n_axes <= AXES_PER_PAGE:
        return [(Path(path), list(results), None if overlay is None else list(overlay), "")]
    path = Path(path)
    out = []
    for a in range(0, n_axes, AXES_PER_PAGE):
        b = min(a + AXES_PER_PAGE, n_axes) - 1
        keep = [i for i, r in enumerate(results) if a <= r.axis <= b]
        f = path if a == 0 else path.with_name(f"{path.stem}_axes{a}-{b}{path.suffix}")
        out.append((f, [results[i] for i in keep],
                    None if overlay is None else [overlay[i] for i in keep],
                    f"axes {a}-{b} of {n_axes}"))
    return out


def fig7(results: Sequence[RunResult], path: Path, overlay: Sequence[RunResult] | None = None,
         title: str = "") -> None:
    """Write a PNG: row 1 positions (mm), row 2 forces (N: f_h master, f_e slave); with
    ``overlay`` (the other engine's runs of the same scenarios) its four curves dotted on top
    and a third row with the position difference in LSB_x. One legend per row, outside the
    panels, so that no curve is hidden."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per = 2 if overlay is None else 3  # panel rows of one run
    # several axis pairs: a grid, a column per scenario and a block of rows per axis
    names = list(dict.fromkeys(r.name for r in results))
    shown = sorted({r.axis for r in results})  # a page of a multi-axis figure: some axes
    n_axes = len(shown)
    several = max(shown) > 0
    place = [(per * shown.index(r.axis), names.index(r.name)) if several else (0, c)
             for c, r in enumerate(results)]
    cols = len(names) if several else len(results)
    rows = per * n_axes if several else per
    col_w = min(4.0, (MAX_WIDTH_IN - 2.2) / cols)  # at most MAX_WIDTH_IN wide
    row_h = 2.8 if not several else 2.3
    fig, axes = plt.subplots(rows, cols, figsize=(col_w * cols + 2.2, row_h * rows),
                             squeeze=False, sharex="col", dpi=110)
    fig.patch.set_facecolor("white")
    for c, r in enumerate(results):
        assert r.phys is not None, "plot needs recorded traces"
        Ts = r.run.params.controller.Ts
        t = np.arange(r.steps) * Ts
        x_m, x_s, f_h, f_e = (r.phys[:, i] for i in range(4))
        top, col = place[c]
        ax_x, ax_f = axes[top, col], axes[top + 1, col]
        label = "float" if r.run.model.arithmetic is Arithmetic.FLOAT else "fixed"
        ax_x.plot(t, 1e3 * x_m, "-", color="C0", lw=1.4, label=f"master x_m ({label})")
        ax_x.plot(t, 1e3 * x_s, "--", color="C3", lw=1.4, label=f"slave x_s ({label})")
        ax_f.plot(t, f_h, "-", color="C0", lw=1.4, label=f"operator f_h ({label})")
        ax_f.plot(t, f_e, "--", color="C3", lw=1.4, label=f"environment f_e ({label})")
        sc = r.run.scenario
        if sc.x_w is not None:
            ax_x.axhline(1e3 * sc.x_w, color="0.6", lw=0.8, ls="-.", label="wall x_w")
        if overlay is not None:
            o = overlay[c]
            assert o.phys is not None
            to = np.arange(o.steps) * Ts
            lo = "float" if o.run.model.arithmetic is Arithmetic.FLOAT else "fixed"
            style = {"color": "k", "lw": 0.8, "zorder": 5}
            ax_x.plot(to, 1e3 * o.phys[:, 0], ":", label=f"x_m ({lo})", **style)
            ax_x.plot(to, 1e3 * o.phys[:, 1], "-.", label=f"x_s ({lo})", **style)
            ax_f.plot(to, o.phys[:, 2], ":", label=f"f_h ({lo})", **style)
            ax_f.plot(to, o.phys[:, 3], "-.", label=f"f_e ({lo})", **style)
            ax_d = axes[top + 2, col]
            n = min(r.steps, o.steps)
            lsb = r.run.params.LSB_x
            dx = (r.phys[:n, :2] - o.phys[:n, :2]) / lsb
            ax_d.plot(to[:n], dx[:, 0], "-", color="C0", lw=0.8, label="x_m difference")
            ax_d.plot(to[:n], dx[:, 1], "--", color="C3", lw=0.8, label="x_s difference")
            ax_d.set_ylabel(f"{label} − {lo} [LSB_x]")
            ax_d.grid(True, lw=0.4, alpha=0.6)
        letter = "abcdefghijklmnopqrstuvwxyz"[c % 26]
        ax_x.set_title(f"({letter}) {sc.name}" + (f", axis {r.axis}" if several else ""))
        ax_x.set_ylabel("position [mm]")
        ax_f.set_ylabel("force [N]")
        axes[-1, col].set_xlabel("time [s]")
        for ax in (ax_x, ax_f):
            ax.grid(True, lw=0.4, alpha=0.6)
    row_legends(axes[:per])  # the first axis's rows: every later block repeats its labels
    if title:
        fig.suptitle(title, fontsize=10)
    save_png(fig, path, top_in=0.35 if title else 0.0)


def row_legends(axes: Any) -> None:
    """One legend per row of a panel grid, right of its last panel (hides no curve): every
    label of the row's panels once."""
    for row in range(axes.shape[0]):
        handles: dict[str, object] = {}
        for c in range(axes.shape[1]):
            for h, lab in zip(*axes[row, c].get_legend_handles_labels(), strict=True):
                handles.setdefault(lab, h)
        axes[row, -1].legend(list(handles.values()), list(handles), fontsize=7,
                             loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)


def save_png(fig: Any, path: Path, top_in: float = 0.0) -> None:
    """Write a figure as PNG via a temporary sibling (no date stamp: same figure, same
    bytes) and close it; ``top_in``: inches kept free at the top (a suptitle's)."""
    import matplotlib.pyplot as plt

    if top_in > 0:
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - top_in / fig.get_figheight()))
    else:
        fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png", metadata={"Software": None})
    plt.close(fig)
    tmp.replace(path)
