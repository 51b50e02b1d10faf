"""The planar2 arm's figure: per scenario, the master's and the slave's end-effector paths
in the plane (the walls drawn), and the hand's and the walls' Cartesian forces over time.

Everything is read from the recorded joint traces: the end effector from the joint arcs
(the engine's forward kinematics), the Cartesian forces from the joint forces,
F = J(q)⁻ᵀ·(l_k·f_k) (the torques the engine reports, f_k = τ_k/l_k)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .engines import physics
from .engines.sim import RunResult, plant_row
from .params import Arm

#: points plotted per curve (the traces are subsampled evenly)
POINTS = 4000


def cartesian(j0: RunResult, j1: RunResult, arm: Arm, step: int = 1
              ) -> dict[str, np.ndarray]:
    """The end-effector positions p_m, p_s (from the home point) [m] and the hand's and the
    walls' forces F_h, F_e [N], (n, 2) each, of one device's two joint runs (every
    ``step``-th period)."""
    assert j0.phys is not None and j1.phys is not None
    P = plant_row(j0.run.params, j0.run.scenario, arm)[None, :]
    ls = np.array([arm.l1, arm.l2])
    idx = np.arange(0, j0.steps, step)
    x0, y0 = P[0, physics.Pl.X0], P[0, physics.Pl.Y0]
    out: dict[str, np.ndarray] = {k: np.zeros((len(idx), 2)) for k in ("p_m", "p_s", "F_h", "F_e")}
    for n, i in enumerate(idx):
        for who, col, force, fcol in (("p_m", 0, "F_h", 2), ("p_s", 1, "F_e", 3)):
            q1 = arm.q1 + j0.phys[i, col] / ls[0]
            q2 = arm.q2 + j1.phys[i, col] / ls[1]
            x, y, a, b, c, d = physics._arm_kin(P, 0, q1, q2)
            out[who][n] = (x - x0, y - y0)
            tau = ls * np.array([j0.phys[i, fcol], j1.phys[i, fcol]])
            # least squares: a pose at the elbow's singularity draws, it does not raise
            out[force][n] = np.linalg.lstsq(np.array([[a, b], [c, d]]).T, tau, rcond=None)[0]
    out["t"] = idx * j0.run.params.controller.Ts
    return out


def arm_figure(results: Sequence[RunResult], arm: Arm, path: Path, title: str = "") -> None:
    """Write a PNG, one column per scenario (its joint runs adjacent, joint 0 first): the
    paths (mm; master solid, slave dashed, walls grey) and the forces (N; x and y)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plot import row_legends, save_png

    pairs = [(results[i], results[i + 1]) for i in range(0, len(results), 2)]
    fig, axes = plt.subplots(2, len(pairs), figsize=(4.2 * len(pairs) + 1.8, 6.4),
                             squeeze=False, dpi=110)
    fig.patch.set_facecolor("white")
    for c, (j0, j1) in enumerate(pairs):
        d = cartesian(j0, j1, arm, max(1, j0.steps // POINTS))
        ax_p, ax_f = axes[0, c], axes[1, c]
        ax_p.plot(1e3 * d["p_m"][:, 0], 1e3 * d["p_m"][:, 1], "-", color="C0", lw=1.2,
                  label="master end effector")
        ax_p.plot(1e3 * d["p_s"][:, 0], 1e3 * d["p_s"][:, 1], "--", color="C3", lw=1.2,
                  label="slave end effector")
        for k, axis_run in enumerate((j0, j1)):
            x_w = axis_run.run.scenario.x_w
            if x_w is not None:
                (ax_p.axvline if k == 0 else ax_p.axhline)(1e3 * x_w, color="0.5", lw=1.0,
                                                           ls="-.", label="wall")
        ax_p.set_aspect("equal", adjustable="datalim")
        ax_p.set_xlabel("x [mm] (from the home point)")
        ax_p.set_ylabel("y [mm]")
        ax_p.set_title(f"({'abcdefghijklmnopqrstuvwxyz'[c % 26]}) {j0.name}")
        for k, (axis, style) in enumerate((("x", "-"), ("y", ":"))):
            ax_f.plot(d["t"], d["F_h"][:, k], style, color="C0", lw=1.1,
                      label=f"operator F_h,{axis}")
            ax_f.plot(d["t"], d["F_e"][:, k], style, color="C3", lw=1.1,
                      label=f"environment F_e,{axis}")
        ax_f.set_xlabel("time [s]")
        ax_f.set_ylabel("end-effector force [N]")
        for ax in (ax_p, ax_f):
            ax.grid(True, lw=0.4, alpha=0.6)
    row_legends(axes)
    if title:
        fig.suptitle(title, fontsize=10)
    save_png(fig, path)
