"""One run of the pipeline on one configuration, owned in one place.

    config → controller graph → fixed-point design → bit-true netlist → targets

:class:`Pipeline` builds each of these once, on first use, and the closed loops that several
stages read (the float reference and the fixed-point runs of the scenarios, with their node
ranges) run once, as one batch per engine. Every command, the main job and the tests go
through it: nothing else builds the graph from the parameters.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

from .config import Config, config_hash
from .engines.differences import node_ranges
from .engines.sim import FloatController, RunResult, axis_runs, simulate
from .errors import UserError
from .fixedpoint.design import Design, resolve_design
from .load import controller_graph, load_config
from .model.graph import Graph
from .netlist.lowering import lower
from .netlist.netlist import Netlist
from .params import Scenario
from .targets.base import TargetOptions


class Pipeline:
    """The graph, design, netlist and closed-loop runs of one config (each computed once)."""

    def __init__(self, cfg: Config | None = None, graph: Graph | None = None) -> None:
        """``graph``: a graph built in code, in place of the config's controller (its I/O as
        the teleoperator's: two input codes, two output codes)."""
        self.cfg = cfg if cfg is not None else load_config(None)
        self._float: dict[tuple[str, int], RunResult] = {}
        self._fixed: dict[tuple[str, int], RunResult] = {}
        if graph is not None:
            self.__dict__["graph"] = graph  # the cached property, set

    # --- the models ---------------------------------------------------------------------------
    @cached_property
    def graph(self) -> Graph:
        """The controller's dataflow graph, built from the parameters: one graph on every
        axis (``[axes] n``), refused when an axis's parameters would change its constants."""
        p = self.cfg.params
        g = controller_graph(p)
        for k in range(p.axes.n if p.axes.n > 1 else 0):
            gk = controller_graph(p.axis(k))
            if gk != g:
                diff = next((a.name for a, b in zip(g, gk, strict=False) if a != b), "?")
                raise UserError(
                    f"{self.cfg.source}: axis {k}'s [plant] values change the controller's "
                    f"constant {diff}: every axis runs one controller (one datapath); give "
                    "the controller's model explicitly ([controller] m_m_nom, m_s_nom; "
                    "[smc_fc] F_c) or the same plant value on every axis")
        return g

    @cached_property
    def float_model(self) -> FloatController:
        return FloatController(self.graph)

    @cached_property
    def design(self) -> Design:
        """The fixed-point design the config describes (derived IWLs read the float ranges
        of all its scenarios)."""
        d = resolve_design(self.graph, self.cfg.types, self.cfg.source,
                           float_ranges=lambda: self.float_ranges)
        lower(d)  # every exact intermediate within the width limit, before any work
        return d

    @property
    def netlist(self) -> Netlist:
        return lower(self.design)

    @cached_property
    def config_hash(self) -> str:
        return config_hash(self.cfg)

    @cached_property
    def target_options(self) -> TargetOptions:
        """What the targets need besides the netlist (config hash, clock, period)."""
        hw = self.cfg.params.hardware
        return TargetOptions(self.config_hash, clock_hz=round(hw.clock_hz),
                             period_s=self.cfg.params.controller.Ts, max_levels=hw.max_levels,
                             dsp=hw.dsp, const_mult=hw.const_mult,
                             axes=self.cfg.params.axes.n)

    # --- scenarios and runs -------------------------------------------------------------------
    @property
    def scenarios(self) -> list[Scenario]:
        return list(self.cfg.params.scenarios)

    def select(self, name: str = "all") -> list[Scenario]:
        """``all`` or one scenario by name (UserError naming the valid ones)."""
        p = self.cfg.params
        if name == "all":
            return list(p.scenarios)
        try:
            return [p.scenario(name)]
        except KeyError:
            raise UserError(f"unknown scenario '{name}'; choose one of: "
                            f"{', '.join(p.scenario_names)}, all") from None

    def _runs(self, memo: dict[tuple[str, int], RunResult], model: object,
              scenarios: Sequence[Scenario] | None) -> list[RunResult]:
        scs = self.scenarios if scenarios is None else list(scenarios)
        want = [r for s in scs for r in axis_runs(self.cfg.params, s, model)]  # type: ignore[arg-type]
        todo = [r for r in want if r.key not in memo]
        if todo:  # one batch: recorded traces and node ranges, reused by every stage
            for res in simulate(todo, record=True, track_ranges=True):
                memo[res.key] = res
        return [memo[r.key] for r in want]

    def float_runs(self, scenarios: Sequence[Scenario] | None = None) -> list[RunResult]:
        """Float closed loops (recorded, with node ranges) of the scenarios (default all),
        every axis of each (``[axes] n``) in turn."""
        return self._runs(self._float, self.float_model, scenarios)

    def fixed_runs(self, scenarios: Sequence[Scenario] | None = None) -> list[RunResult]:
        """Fixed-point closed loops of the design (recorded, with raw node ranges), every
        axis of each scenario in turn."""
        return self._runs(self._fixed, self.design, scenarios)

    @cached_property
    def float_ranges(self) -> dict[str, tuple[float, float]]:
        """Min/max of every node over all scenarios, float closed loop (range analysis)."""
        return node_ranges(self.graph, self.float_runs())

    @cached_property
    def fixed_ranges(self) -> dict[str, tuple[float, float]]:
        """Real-valued min/max of every node over the fixed-point closed loops."""
        return node_ranges(self.graph, self.fixed_runs(), self.design)


def design_for(cfg: Config) -> Design:
    """The design a config describes (a shorthand for ``Pipeline(cfg).design``)."""
    return Pipeline(cfg).design
