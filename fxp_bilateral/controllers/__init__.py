"""Controllers as data: the built-in controllers and the loader of a user's own.

A controller is a Python module with a build function ``build(p: Params) -> Graph`` that
describes the controller as a dataflow graph with :class:`~fxp_bilateral.model.graph.
GraphBuilder` (inputs: ADC codes, outputs: DAC codes, constants from the parameters, design
groups, a doc per node). Optionally the module defines ``TITLE`` (one line for the headers of
the generated files) and ``DESIGN_RULES`` (a ``[types]`` table: the word lengths a config
without its own ``[types]`` gets; IWLs always come from the float ranges).

``[controller] name`` or ``--controller`` selects it: ``smc`` (the paper's sliding-mode
controller, the default), ``4ch`` (the paper's practical 4-channel architecture) or
``path/to/module.py:build`` (``:build`` may be left out). Nothing downstream — engines,
netlist, targets, analyses — knows which one runs: they read the graph.

The teleoperator closes the loop through a fixed interface: inputs in order = the master and
slave position ADC codes (``[sensors] adc_bits``), outputs in order = the master and slave
force DAC codes (``[sensors] dac_bits``); :func:`build_graph` checks it.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import ModuleType
from typing import Any

from ..errors import UserError
from ..fixedpoint.tables import default_rules_table, merge_types
from ..model.builder import GraphBuilder
from ..model.graph import Graph, GraphError, IoFormat, Node, Op
from ..params import Params

__all__ = ["BUILTIN", "ControllerInfo", "Graph", "GraphBuilder", "GraphError", "IoFormat",
           "Node", "Op", "Params", "build_graph", "controller_info"]

#: the built-in controllers: name → module
BUILTIN: dict[str, str] = {"smc": "fxp_bilateral.controllers.smc",
                           "4ch": "fxp_bilateral.controllers.fourch",
                           "smc_fc": "fxp_bilateral.controllers.smc_fc"}

def generic_rules() -> dict[str, Any]:
    """The design rules every controller starts from ([types.default] of the seed file:
    25-bit data, 18-bit constants, round half-even, saturate, 1 margin bit)."""
    return {"default": dict(default_rules_table()["default"])}


@dataclass(frozen=True)
class ControllerInfo:
    """A loaded controller: how to build its graph and its default design rules."""

    ref: str  #: as selected: "smc", "4ch" or "path/to/module.py:build"
    title: str
    build: Callable[[Params], Graph] = field(repr=False)
    rules: dict[str, Any] = field(repr=False)  #: [types] table without explicit types
    #: the [types] table of the built-in default configuration (a committed design, or rules)
    default_types: dict[str, Any] = field(repr=False)


def _load_file(ref: str) -> tuple[ModuleType, str]:
    path_s, _, func = ref.partition(":") if not ref.endswith(".py") else (ref, "", "")
    func = func or "build"
    path = Path(path_s)
    if path.suffix != ".py":
        raise UserError(f"controller '{ref}': not a built-in ({', '.join(BUILTIN)}) nor a "
                        "Python file; give path/to/module.py:build")
    if not path.is_file():
        raise UserError(f"controller '{ref}': file {path_s} not found; check the path")
    digest = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:12]
    name = f"fxpb_user_controller_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise UserError(f"controller '{ref}': cannot load {path_s} as a Python module")
    mod = importlib.util.module_from_spec(spec)
    folder = str(path.resolve().parent)  # the module may import its sibling files
    sys.path.insert(0, folder)
    bytecode = sys.dont_write_bytecode
    sys.dont_write_bytecode = True  # no __pycache__ written beside the user's files
    try:
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    except Exception as e:  # the user's module: any error is a bad input
        sys.modules.pop(name, None)
        raise UserError(f"controller '{ref}': importing {path_s} failed "
                        f"({e.__class__.__name__}: {e}); fix the module") from None
    finally:
        sys.path.remove(folder)
        sys.dont_write_bytecode = bytecode
    return mod, func


@lru_cache(maxsize=32)
def controller_info(ref: str) -> ControllerInfo:
    """Load the controller ``ref`` (UserError naming what is wrong and the fix)."""
    if ref in BUILTIN:
        mod, func = importlib.import_module(BUILTIN[ref]), "build"
    else:
        mod, func = _load_file(ref)
    build = getattr(mod, func, None)
    if not callable(build):
        raise UserError(f"controller '{ref}': the module has no function {func}(params); "
                        "define build(p: Params) -> Graph")
    rules = generic_rules()
    extra = getattr(mod, "DESIGN_RULES", None)
    if extra is not None:
        if not isinstance(extra, dict):
            raise UserError(f"controller '{ref}': DESIGN_RULES must be a dict (a [types] "
                            "table)")
        rules = merge_types(rules, extra)
    # a built-in's committed explicit design (for the default parameters), else the rules
    default_types = getattr(mod, "DEFAULT_DESIGN", None) or rules
    stem = Path(ref.partition(":")[0] if not ref.endswith(".py") else ref).stem
    title = getattr(mod, "TITLE", None) or f"controller {stem}"  # no path in the files
    if not isinstance(title, str) or not title.isprintable() or "*/" in title or \
            not title.isascii():
        raise UserError(f"controller '{ref}': TITLE must be one line of printable ASCII "
                        "without '*/' (it heads every generated file)")
    return ControllerInfo(ref, str(title), build, rules, default_types)


def build_graph(p: Params) -> Graph:
    """The graph of the controller ``p.controller.name`` for the parameters ``p``, checked
    against the teleoperator's interface (two ADC inputs, two DAC outputs); the loader
    (:func:`fxp_bilateral.load.controller_graph`) checks every target's reserved names too."""
    ref = p.controller.name
    info = controller_info(ref)
    try:
        g = info.build(p)
    except UserError:
        raise
    except (GraphError, ValueError) as e:
        raise UserError(f"controller '{ref}': {e}") from None
    except Exception as e:  # a user's build function failing is a bad input, one line
        raise UserError(f"controller '{ref}': build() failed ({e.__class__.__name__}: {e}"
                        f"{_fields_hint(p, e)}){_user_frame(ref, e)}; fix the module") from None
    if not isinstance(g, Graph):
        raise UserError(f"controller '{ref}': build() returned {type(g).__name__}, not a "
                        "Graph; return GraphBuilder.build(outputs)")
    if not g.title:
        g = Graph(g.nodes, g.outputs, g.estimates, info.title)
    _check_interface(ref, g, p)
    return g


def _user_frame(ref: str, e: BaseException) -> str:
    """`` at FILE:LINE in FUNC: SOURCE`` of the innermost frame in the user's module's folder
    (empty for a built-in controller)."""
    import traceback

    if ref in BUILTIN:
        return ""
    folder = Path(ref.partition(":")[0] if not ref.endswith(".py") else ref).resolve().parent
    frames = [f for f in traceback.extract_tb(e.__traceback__)
              if Path(f.filename).resolve().parent == folder]
    if not frames:
        return ""
    f = frames[-1]
    return f" at {Path(f.filename).name}:{f.lineno} in {f.name}: {(f.line or '').strip()}"


def _fields_hint(p: Params, e: BaseException) -> str:
    """For a wrong attribute of the parameters: the fields the object has."""
    import dataclasses

    obj = getattr(e, "obj", None)
    if not isinstance(e, AttributeError) or obj is None or not dataclasses.is_dataclass(obj):
        return ""
    where = "p"
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        if v is obj:
            where = f"p.{f.name}"
        elif isinstance(v, tuple) and any(x is obj for x in v):
            where = f"p.{f.name}[i]"
    names = ", ".join(f.name for f in dataclasses.fields(obj))
    extra = ""
    if obj is p:
        props = [k for k, v in vars(Params).items() if isinstance(v, property)]
        extra = f"; derived: {', '.join(props)}; method: scenario(name)"
    return f"; {where} fields: {names}{extra}; every field: docs/reference.md"


def _check_interface(ref: str, g: Graph, p: Params) -> None:
    ins, outs = g.inputs, [g[o] for o in g.outputs]
    if len(ins) != 2 or len(outs) != 2:
        raise UserError(f"controller '{ref}': the teleoperator needs 2 inputs (master, slave "
                        f"position ADC codes) and 2 outputs (master, slave force DAC codes); "
                        f"the graph has {len(ins)} and {len(outs)}")
    adc, dac = p.sensors.adc_bits, p.sensors.dac_bits
    for n in ins:
        assert n.io is not None
        if n.io.bits != adc:
            raise UserError(f"controller '{ref}': input {n.name} has {n.io.bits} bits but "
                            f"[sensors] adc_bits = {adc}; build it with p.sensors.adc_bits")
    for n in outs:
        assert n.io is not None
        if n.io.bits != dac:
            raise UserError(f"controller '{ref}': output {n.name} has {n.io.bits} bits but "
                            f"[sensors] dac_bits = {dac}; build it with p.sensors.dac_bits")
