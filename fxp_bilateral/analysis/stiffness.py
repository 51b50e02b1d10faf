"""The stiffness map: the stiffest wall the sampled closed loop stays stable on.

For each wall damping B_e of a grid (from an undamped wall, B_e = 0, to 20 N·s/m), each
computation delay (0 or 1 period) and each force sensing (the graph's observers, paper
eq. 54, or ideal force sensing in their place), the largest K_e such that the closed loop
with the operator's hand and a wall (K_e, B_e) in permanent contact is stable for every
stiffness from 0 up to it. Search: K_e = 0 and a log grid of ``per_decade`` points per decade
from 1 N/m to ``K_max``, every point of every curve in one batched eigenvalue problem, then
bisection (in log K_e) between the last stable and the first unstable grid point. ``None``:
stable over the whole range; 0: unstable even without a wall.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import Params
from .linear import ControllerSS, Sensing
from .plant import closed_loop
from .stability import spectral_radius

#: the B_e grid of the map [N·s/m]
B_E_GRID: tuple[float, ...] = (0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
#: the top of the K_e search [N/m]
K_MAX = 1e9


@dataclass(frozen=True)
class MapPoint:
    B_e: float
    K_e_max: float | None  #: None: stable up to K_MAX
    delay_steps: int
    sensing: Sensing

    def to_json(self) -> dict[str, Any]:
        k = None if self.K_e_max is None else float(f"{self.K_e_max:.6g}")
        return {"B_e": self.B_e, "K_e_max": k, "delay_steps": self.delay_steps,
                "sensing": self.sensing}


def stiffness_map(p: Params, ctrls: dict[Sensing, ControllerSS], K_h: float, B_h: float,
                  B_e: Sequence[float] = B_E_GRID, delays: Sequence[int] = (0, 1),
                  K_max: float = K_MAX, per_decade: int = 8, bisections: int = 24
                  ) -> list[MapPoint]:
    """The map (module doc) for the controllers of ``ctrls`` (sensing name → model)."""
    grid = np.concatenate([[0.0], np.logspace(0.0, np.log10(K_max),
                                              int(round(per_decade * np.log10(K_max))) + 1)])
    out: list[MapPoint] = []
    for sensing, ctrl in ctrls.items():
        for d in delays:
            be = np.asarray(B_e, dtype=np.float64)
            KE, BE = np.meshgrid(grid, be)  # (n_B, n_K)
            rho = spectral_radius(closed_loop(p, ctrl, K_h, B_h, KE, BE, d).A)
            stable = rho < 1.0
            for i, b in enumerate(be):
                out.append(MapPoint(float(b), _edge(p, ctrl, K_h, B_h, float(b), d, grid,
                                                    stable[i], bisections), d, sensing))
    return out


def _edge(p: Params, ctrl: ControllerSS, K_h: float, B_h: float, B_e: float, delay: int,
          grid: np.ndarray, stable: np.ndarray, bisections: int) -> float | None:
    if stable.all():
        return None
    j = int(np.argmin(stable))  # first unstable grid point
    if j == 0:
        return 0.0
    lo, hi = np.log(grid[j - 1]) if j > 1 else np.log(grid[1]) - 20.0, np.log(grid[j])
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        r = spectral_radius(closed_loop(p, ctrl, K_h, B_h, np.exp(mid), B_e, delay).A)
        if float(r) < 1.0:
            lo = mid
        else:
            hi = mid
    return float(np.exp(lo))


def format_map(points: Sequence[MapPoint], names: Mapping[str, str] | None = None) -> str:
    """A table: one row per B_e, one column per (sensing, delay); ``names``: a column's name
    for a sensing other than its own (a graph without force estimates runs "as built")."""
    keys = sorted({(m.sensing, m.delay_steps) for m in points},
                  key=lambda k: (k[0] is not Sensing.OBSERVER, k[1]))
    name = dict(names or {})
    head = f"{'B_e [N·s/m]':>12s}" + "".join(
        f"  {name.get(str(s), str(s)) + ', delay ' + str(d):>20s}" for s, d in keys)
    rows = [head]
    for b in sorted({m.B_e for m in points}):
        cells = []
        for s, d in keys:
            (m,) = [q for q in points if q.B_e == b and q.sensing == s and q.delay_steps == d]
            cells.append(f"  {'stable to 1e9' if m.K_e_max is None else f'{m.K_e_max:.4g}':>20s}")
        rows.append(f"{b:12g}" + "".join(cells))
    return "\n".join(rows)
