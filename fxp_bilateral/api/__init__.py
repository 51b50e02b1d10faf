"""The Python API of fxp-bilateral: everything the command line does, as functions returning
dataclasses (``to_json()``, numpy arrays, ``table()``/``text()``, ``plot()``), never printed
text. The CLI is a thin layer over it; bad input raises :class:`UserError` with the CLI's
one-line message. Worked example and reference: ``docs/api.md``.

    from fxp_bilateral import api

    p = api.load()                                  # the paper's parameters, design, graph
    sim = api.simulate(p, "hard", engine="fixed")   # arrays, metrics, the verdict
    sim.traces["hard"].x_m                          # numpy array [m], one entry per period
    api.generate(p, "c", out="build/generated")     # C99 into build/generated/c/
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

from ..analysis.report import Analysis, AxesAnalysis
from ..compare import Comparison
from ..compare import compare_controllers as compare
from ..config import Config
from ..controllers import ControllerInfo, controller_info
from ..errors import UserError
from ..fixedpoint.calculator import QuantizeResult, quantize_value
from ..flow import run_flow
from ..params import Params
from ..pipeline import Pipeline, open_pipeline, pipeline_for
from ..stages.codegen import (
    DEFAULT_GENERATED,
    DEFAULT_VECTORS,
    Generated,
    Vectors,
    Verification,
    generate,
    units_note,
    vectors,
    verify,
)
from ..stages.design_report import DesignReport, design_of
from ..stages.explore import Optimization, SweepResult, optimize, sweep
from ..stages.hardware import (
    AxesTradeOff,
    HwReport,
    PnrReport,
    TradeOff,
    axes_trade_off,
    hw_report,
    place_and_route,
    trade_off,
)
from ..stages.result import FlowResult
from ..stages.simulation import Simulation, Trace, fixed_report, simulate
from ..tolerance import Tolerance, Verdict

__all__ = [
    "AxesTradeOff", "axes_trade_off", "analyze_axes", "Analysis", "AxesAnalysis", "Comparison",
    "Config",
    "ControllerInfo", "DEFAULT_GENERATED",
    "DEFAULT_VECTORS", "DesignReport", "FlowResult", "Generated", "HwReport", "Optimization",
    "Params", "Pipeline", "PnrReport", "QuantizeResult", "Simulation", "SweepResult",
    "Tolerance", "Trace", "TradeOff", "UserError", "Vectors", "Verdict", "Verification",
    "analyze", "compare", "controller", "design", "fixed_report", "flow", "generate",
    "hw_report", "load", "optimize", "place_and_route", "quantize", "simulate", "sweep",
    "trade_off", "units_note", "vectors", "verify", "with_dsp",
]


Log = Callable[[str], None]


def load(config: str | os.PathLike[str] | Config | None = None, controller: str | None = None,
         dsp: int | None = None) -> Pipeline:
    """The pipeline of a configuration: the TOML file ``config`` over the built-in default
    (None: the default, the paper's parameters), the controller ``controller`` (``smc``,
    ``4ch`` or ``path/to/module.py:build``) over its ``[controller] name``, and ``dsp``
    over its ``[hardware] dsp``. The graph, design and closed loops are computed once, on
    first use, and shared by every function that takes the pipeline."""
    if isinstance(config, Config):
        pipe = pipeline_for(config, controller) if controller is not None else Pipeline(config)
    else:
        pipe = open_pipeline(None if config is None else Path(config), controller=controller)
    return pipe if dsp is None else with_dsp(pipe, dsp)


def with_dsp(pipe: Pipeline, dsp: int) -> Pipeline:
    """The same configuration with the HDL datapath on ``dsp`` shared multiplier units
    (0: fully parallel)."""
    if isinstance(dsp, bool) or not isinstance(dsp, int) or not 0 <= dsp <= 1024:
        raise UserError(f"--dsp {dsp}: give a number of multiplier units in 0..1024")
    p = pipe.cfg.params
    if dsp == p.hardware.dsp:
        return pipe
    params = dataclasses.replace(p, hardware=dataclasses.replace(p.hardware, dsp=dsp))
    return Pipeline(dataclasses.replace(pipe.cfg, params=params))


def controller(ref: str) -> ControllerInfo:
    """A controller by name (``smc``, ``4ch``) or ``path/to/module.py:build``: its title,
    build function and design rules (the graph of a pipeline: ``load(...).graph``)."""
    return controller_info(ref)


def design(pipe: Pipeline) -> DesignReport:
    """Every node's type, modes, range and overflow margin, the constants and their
    quantization errors, the products and their DSP48E use, the HDL latency."""
    return design_of(pipe)


def analyze(pipe: Pipeline, exact: bool = False, narrow_wl: int | None = 22) -> Analysis:
    """The sampled-data analysis of the controller that will run: eigenvalues per scenario,
    the stiffness map, the hybrid matrix, Z_t and Llewellyn's η, limit cycles at rest."""
    from ..analysis.report import analyze as run

    if narrow_wl is not None and not 2 <= narrow_wl <= 64:
        raise UserError(f"--narrow-wl {narrow_wl}: give a word length in 2..64")
    return run(pipe, exact=exact, narrow_wl=narrow_wl)


def analyze_axes(pipe: Pipeline, exact: bool = False, narrow_wl: int | None = 22
                 ) -> AxesAnalysis:
    """:func:`analyze` of every axis pair of the device (``[axes] n``; independent axes:
    each axis its own plant, hand, walls and scenarios under the one design), axis 0 first:
    a sequence of :class:`Analysis` with ``worst()`` and ``to_json()``."""
    from ..analysis.report import analyze_axes as run

    if narrow_wl is not None and not 2 <= narrow_wl <= 64:
        raise UserError(f"--narrow-wl {narrow_wl}: give a word length in 2..64")
    return AxesAnalysis(tuple(run(pipe, exact=exact, narrow_wl=narrow_wl)))


def quantize(value: str | float, type: str, round: str = "half-even",
             overflow: str = "saturate") -> QuantizeResult:
    """One exact decimal value (a string is parsed exactly, never through float) quantized to
    a fixed-point type (``"<±16,4>"``, ``"fixed<16,4>"``, ``"fxp-s16/12"`` …)."""
    return quantize_value(value if isinstance(value, str) else repr(float(value)), type,
                          round, overflow)


def flow(pipe: Pipeline, out: str | os.PathLike[str] = "build", force: bool = False,
         verify: bool = False, tolerance: Tolerance | str | None = None,
         log: Log = lambda s: None) -> FlowResult:
    """The main job into the folder ``out`` (replaced as a whole): every stage's result as
    an object, and the files written from them (docs/reference.md)."""
    from ..stages.simulation import tolerance_of

    return run_flow(pipe, Path(out), force=force, log=log, verify=verify,
                    tolerance=tolerance_of(pipe, tolerance))



