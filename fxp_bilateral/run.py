"""What the analysis, the exploration and the comparison read of one run: the interface
:class:`~fxp_bilateral.pipeline.Pipeline` implements. They take a :class:`Run` and never
import the pipeline (which loads configurations and knows the targets): the dependency points
down, from the pipeline to them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from .config import Config
    from .engines.sim import FloatController, RunResult
    from .fixedpoint.design import Design
    from .model.graph import Graph
    from .netlist.netlist import Netlist
    from .params import Params, Scenario


class Run(Protocol):
    """One configuration's graph, design, netlist and closed-loop runs (each computed once
    by the implementation)."""

    cfg: Config

    @property
    def graph(self) -> Graph: ...

    @property
    def float_model(self) -> FloatController: ...

    @property
    def design(self) -> Design: ...

    @property
    def netlist(self) -> Netlist: ...

    @property
    def scenarios(self) -> list[Scenario]: ...

    @property
    def float_ranges(self) -> dict[str, tuple[float, float]]: ...

    @property
    def fixed_ranges(self) -> dict[str, tuple[float, float]]: ...

    def select(self, name: str = "all") -> list[Scenario]:
        """``all`` or one scenario by name."""
        ...

    def float_runs(self, scenarios: Sequence[Scenario] | None = None) -> list[RunResult]:
        """Float closed loops of the scenarios (default all), every axis of each."""
        ...

    def fixed_runs(self, scenarios: Sequence[Scenario] | None = None) -> list[RunResult]:
        """Fixed-point closed loops of the design, every axis of each scenario."""
        ...

    def with_params(self, params: Params, axis: int = 0) -> Run:
        """The same graph and design on other plant and scenario parameters (one axis of a
        device, a joint at its pose)."""
        ...

    def for_controller(self, name: str) -> Run:
        """The same configuration under the controller ``name`` with its own design."""
        ...
