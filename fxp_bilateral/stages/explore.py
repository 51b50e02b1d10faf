"""Word-length exploration as data: the sweep and the per-node optimiser."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config, config_to_toml
from ..explore.evaluate import Progress
from ..explore.optimize import OptResult, config_of
from ..explore.sweep import SweepResult, data_nodes, parse_wl_range
from ..fileio import write_atomic
from ..pipeline import Pipeline
from ..tolerance import Tolerance
from .simulation import tolerance_of

Log = Callable[[str], None]

__all__ = ["Optimization", "SweepResult", "optimize", "sweep"]


def sweep(pipe: Pipeline, wl: str | Sequence[int] = "12:32", groups: Sequence[str] = (),
          nodes: Sequence[str] = (), scenario: str = "all",
          tolerance: Tolerance | str | None = None, jobs: int = 1,
          scheduler: str | None = None, progress: Progress | None = None) -> SweepResult:
    """One word length for the chosen data nodes (default: every one), each WL of ``wl``
    (``"A:B[:STEP]"`` or a sequence) on every scenario closed loop, in one batch."""
    from ..explore.sweep import sweep as run

    wls = parse_wl_range(wl) if isinstance(wl, str) else list(wl)
    tol = tolerance_of(pipe, tolerance)
    names = data_nodes(pipe, groups, nodes)
    scs = pipe.select(scenario)
    return run(pipe, wls, names, scs, tol, jobs, scheduler, progress)


@dataclass(frozen=True)
class Optimization:
    """The per-node word lengths found, and the design as a config (TOML text)."""

    result: OptResult
    config: Config  #: the optimised design as a configuration
    header: str  #: the written config's comment

    @property
    def config_text(self) -> str:
        """The config as TOML (a controller module named as loaded)."""
        return config_to_toml(self.config, self.header)

    @property
    def word_lengths(self) -> dict[str, int]:
        return dict(self.result.best.wl)

    def to_json(self) -> dict[str, Any]:
        return self.result.summary()

    def text(self) -> str:
        return self.result.format()

    def write_config(self, path: Path, force: bool = False) -> None:
        """The optimised design as a config for flow, generate and verify."""
        text = config_to_toml(self.config, self.header, folder=Path(path).parent)
        write_atomic(Path(path), text, force=force)


def optimize(pipe: Pipeline, tolerance: Tolerance | str | None = None, cost: str = "bits",
             groups: Sequence[str] = (), nodes: Sequence[str] = (), scenario: str = "all",
             jobs: int = 1, scheduler: str | None = None, progress: Progress | None = None,
             log: Log = lambda s: None) -> Optimization:
    """The cheapest per-node word lengths (``cost``: bits, dsp48e or lut) meeting the
    tolerance on every scenario with zero overflows (docs/reference.md)."""
    from ..errors import UserError
    from ..explore.cost import COSTS
    from ..explore.optimize import optimize as run

    if cost not in COSTS:
        raise UserError(f"--cost {cost}: choose one of {', '.join(COSTS)}")
    tol = tolerance_of(pipe, tolerance)
    names = data_nodes(pipe, groups, nodes)
    scs = pipe.select(scenario)
    res = run(pipe, tol, cost, names, scs, jobs, scheduler, progress, log)
    return Optimization(res, *config_of(pipe, res))
