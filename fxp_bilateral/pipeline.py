"""One run of the pipeline on one configuration, owned in one place.

    config → controller graph → fixed-point design → bit-true netlist → targets

:class:`Pipeline` builds each of these once, on first use, and the closed loops that several
stages read (the float reference and the fixed-point runs of the scenarios, with their node
ranges) run once, as one batch per engine. Every command, the main job and the tests go
through it; :func:`open_pipeline` takes the graph the loader built while checking the
configuration (:func:`~fxp_bilateral.load.load_run`), so a run builds it once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path

from .config import Config, config_hash
from .controllers import controller_info
from .engines.differences import node_ranges
from .engines.sim import FloatController, RunResult, axis_runs, simulate
from .errors import UserError
from .fixedpoint.design import Design, resolve_design
from .load import builtin_config, controller_graph, load_run
from .model.axes import AxisMismatch, at_axis, merge_axes
from .model.graph import Graph
from .netlist.lowering import lower
from .netlist.netlist import Netlist
from .params import Params, Scenario
from .targets.base import TargetOptions


class Pipeline:
    """The graph, design, netlist and closed-loop runs of one config (each computed once)."""

    def __init__(self, cfg: Config | None = None, graph: Graph | None = None, *,
                 built: Graph | None = None) -> None:
        """``graph``: a graph built in code, in place of the config's controller (its I/O as
        the teleoperator's: two input codes, two output codes); ``built``: the config's
        controller graph on axis 0 as the loader built it (:func:`open_pipeline`), not built
        again."""
        self.cfg = cfg if cfg is not None else builtin_config()
        self._built = built
        self._float: dict[tuple[str, int], RunResult] = {}
        self._fixed: dict[tuple[str, int], RunResult] = {}
        if graph is not None:
            self.__dict__["graph"] = graph  # the cached property, set

    # --- the models ---------------------------------------------------------------------------
    @cached_property
    def graph(self) -> Graph:
        """The controller's dataflow graph, built from the parameters: one graph on every
        axis (``[axes] n``), where a constant an axis's parameters change is a per-axis
        constant (:mod:`.model.axes`); refused when an axis's parameters would change more
        than constants (an operation, a table)."""
        p = self.cfg.params
        g = self._built if self._built is not None else controller_graph(p)
        if p.axes.n > 1:
            graphs = [g] + [controller_graph(p.axis(k)) for k in range(1, p.axes.n)]
            try:
                g = merge_axes(graphs)
            except AxisMismatch as e:
                raise UserError(f"{self.cfg.source}: {e}; every axis runs one controller (one "
                                "datapath): give every axis the same value of what changes it, "
                                "or scale one table by a constant (a constant may differ per "
                                "axis)") from None
        for n in g.per_axis:  # a builder's list of values: one per axis
            if len(n.axis_values or ()) != p.axes.n:
                raise UserError(f"{self.cfg.source}: constant {n.name} has "
                                f"{len(n.axis_values or ())} values (one per axis) but [axes] "
                                f"n = {p.axes.n}; give {p.axes.n} values or one number")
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

    # --- related runs -------------------------------------------------------------------------
    def with_params(self, params: Params, axis: int = 0) -> Pipeline:
        """The same graph and design on other plant and scenario parameters (one axis of a
        device, a joint at its pose): the one datapath of every axis, its per-axis
        constants at their values on ``axis``."""
        other = Pipeline(dataclasses.replace(self.cfg, params=params), at_axis(self.graph, axis))
        other.__dict__["design"] = self.design.at_axis(axis)  # the cached property, set
        return other

    def for_controller(self, name: str) -> Pipeline:
        """The same configuration under the controller ``name`` (:func:`pipeline_for`)."""
        return pipeline_for(self.cfg, name)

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


def open_pipeline(path: str | Path | None, controller: str | None = None) -> Pipeline:
    """The pipeline of the configuration at ``path`` (None: the built-in default) with
    ``controller`` over the file's choice: read, parsed, its graph built and its types
    resolved once (:func:`~fxp_bilateral.load.load_run`), the graph handed on."""
    cfg, graph = load_run(path, controller)
    return Pipeline(cfg, built=graph)


def pipeline_for(cfg: Config, name: str) -> Pipeline:
    """The pipeline of ``cfg`` with controller ``name``. The config's [types] apply to the
    controller it names; another controller gets its own default: its committed design on
    the built-in configuration, else its design rules (IWLs from its own ranges)."""
    if name == cfg.params.controller.name:
        return Pipeline(cfg)
    if cfg == builtin_config(cfg.params.controller.name):  # the built-in parameters
        return Pipeline(builtin_config(name))
    p = cfg.params
    params = dataclasses.replace(p, controller=dataclasses.replace(p.controller, name=name))
    return Pipeline(dataclasses.replace(cfg, params=params, types=controller_info(name).rules))


def design_for(cfg: Config) -> Design:
    """The design a config describes (a shorthand for ``Pipeline(cfg).design``)."""
    return Pipeline(cfg).design
