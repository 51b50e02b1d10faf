"""The analysis's figures: the stiffness map and the transparency plots (stiffness_map.png,
transparency.png), drawn from the analysis's data."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..params import Scenario
from .linear import Sensing
from .stiffness import K_MAX, MapPoint
from .twoport import TwoPort, wall_impedance

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def stiffness_figure(smap: Sequence[MapPoint], walls: Sequence[Scenario],
                     label: Callable[[str], str]) -> Figure:
    """K_e_max against B_e per sensing and delay (a measured edge: a line; stable up to
    the search's top: ▲ at the top, not joined), the scenarios' walls as stars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
    fig.patch.set_facecolor("white")
    styles = {("observer", 0): ("C0", "-", "o"), ("observer", 1): ("C9", "--", "s"),
              ("ideal", 0): ("C3", "-", "P"), ("ideal", 1): ("C1", "--", "v")}
    top = K_MAX
    for (s, d), (color, ls, marker) in styles.items():
        pts = sorted((m for m in smap if m.sensing == s and m.delay_steps == d),
                     key=lambda m: m.B_e)
        if not pts:
            continue
        b = [m.B_e for m in pts]
        k = [np.nan if m.K_e_max is None else max(m.K_e_max, 1.0) for m in pts]
        ax.plot(b, k, ls, color=color, marker=marker, ms=4,
                label=f"{label(s)}, delay {d}")
        above = [bb for bb, m in zip(b, pts, strict=True) if m.K_e_max is None]
        if above:  # at the top, offset per delay so the two do not hide each other
            ax.plot(above, [top * (1.6 if d else 1.0)] * len(above), linestyle="none",
                    marker="^", color=color, ms=7, mfc="none" if d else color)
    ax.axhline(top, color="0.5", lw=0.8, ls=":", label="search top 1e9 N/m "
               "(▲: stable up to it)")
    for w in walls:
        ax.plot([w.B_e], [w.K_e], "k*", ms=10)
        ax.annotate(f" {w.name} wall", (w.B_e, w.K_e), fontsize=8)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("log")
    ax.set_ylim(1e2, 5e9)
    ax.set_xlabel("wall damping B_e [N·s/m]")
    ax.set_ylabel("largest stable K_e [N/m]")
    ax.set_title("stiffness map: stable below the line (▲ filled: delay 0, open: delay 1)",
                 fontsize=9)
    ax.grid(True, which="both", lw=0.4, alpha=0.6)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def transparency_figure(twoports: Mapping[Sensing, TwoPort], walls: Sequence[Scenario],
                        label: Callable[[str], str], freq_hz: np.ndarray,
                        round_off: float) -> Figure:
    """|Z_t/Z_e| for the scenarios' walls, Llewellyn's η and Re{h11}, against frequency.
    |η − 1| below ``round_off`` is round-off of η ≡ 1 and drawn as 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(6.4, 7.6), sharex=True, dpi=110)
    fig.patch.set_facecolor("white")
    f = freq_hz
    for s, tp in twoports.items():
        ls = "-" if s == "observer" else "--"
        name = label(s)
        for i, w in enumerate(walls):
            r = np.abs(tp.Z_t(w.K_e, w.B_e) / wall_impedance(tp.omega, w.K_e, w.B_e))
            axes[0].semilogx(f, 20 * np.log10(r), ls, color=f"C{i}", lw=1.2,
                             label=f"{w.name} wall ({name})")
        d = tp.eta - 1.0
        flat = bool(np.all(np.abs(d) < round_off))
        d = np.where(np.abs(d) < round_off, 0.0, d)
        axes[1].semilogx(f, d, ls, color="k", lw=1.2, label=f"η − 1 ({name})" + (
            f": 0 within round-off (|η − 1| < {round_off:g})" if flat else ""))
        axes[2].semilogx(f, tp.h11.real, ls, color="k", lw=1.2, label=f"Re h11 ({name})")
    axes[0].axhline(0.0, color="0.5", lw=0.8)
    axes[0].set_ylabel("|Z_t/Z_e| [dB]")
    axes[0].set_ylim(-40, 40)
    axes[0].set_title("transmitted impedance (eq. 14) against the wall's", fontsize=9)
    axes[1].axhline(0.0, color="C3", lw=0.8, label="η = 1 (needs η ≥ 1)")
    axes[1].set_yscale("symlog", linthresh=1e-4)
    axes[1].set_ylabel("Llewellyn η(ω) − 1 (eq. 15)")
    axes[2].axhline(0.0, color="C3", lw=0.8)
    axes[2].set_yscale("symlog", linthresh=1e-3)
    axes[2].set_ylabel("Re h11 [N·s/m]")
    axes[2].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(True, which="both", lw=0.4, alpha=0.6)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig
