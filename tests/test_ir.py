"""The cell programs (netlist/ir.py): every cell lowered into the closed set of primitives,
their Python spelling (netlist/ir_python.py) held against the independent node-by-node
reference, and shown failing on a planted lowering defect."""

from __future__ import annotations

import dataclasses
import os
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fxp_bilateral.engines.reference import fixed_run
from fxp_bilateral.load import load_config
from fxp_bilateral.model.graph import SOURCES, Graph, Op
from fxp_bilateral.netlist import ir, ir_python
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline

from .helpers import NARROW, WIDE, stress_codes
from .test_fuzz import design_or_refusal, input_codes, random_graphs


def same_as_reference(pipe: Pipeline, codes: list[tuple[int, int]]) -> None:
    out, st_ = ir_python.run(pipe.netlist, codes)
    ref, rst = fixed_run(pipe.design, codes)
    assert out == ref
    q = [n.name for n in pipe.design.graph.quantized]
    assert {q[j]: k for j, k in st_.first.items()} == rst.overflow_first
    assert {q[j]: c for j, c in st_.counts.items()} == rst.overflow_counts


@pytest.mark.parametrize("controller", ["smc", "4ch", "smc_fc"])
@pytest.mark.parametrize("types", ["default", "narrow", "wide"])
def test_the_programs_of_the_built_in_controllers_equal_the_reference(
        controller: str, types: str) -> None:
    """Every built-in controller (smc_fc: tables, selects, comparisons, clamps), as designed
    and on a narrow (overflowing, wrapping) and a wide (79-bit) design."""
    cfg = load_config(None, controller)
    table = {"narrow": NARROW, "wide": WIDE}.get(types)
    if table is not None:
        cfg = dataclasses.replace(cfg, types=table if controller == "smc" else
                                  {"default": table["default"]}, source=types)
    pipe = Pipeline(cfg)
    same_as_reference(pipe, [(int(a), int(b)) for a, b in stress_codes(1200, seed=4)])


@settings(max_examples=int(os.environ.get("FXPB_FUZZ_EXAMPLES", "0")) or 40, deadline=None,
          derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(gt=random_graphs(), data=st.data())
def test_the_programs_of_random_graphs_equal_the_reference(
        gt: tuple[Graph, dict[str, Any]], data: st.DataObject) -> None:
    """The fuzzer's random graphs (every op, squares, constants at the range's ends, extreme
    types, primed registers) on its random codes."""
    graph, types = gt
    pipe = design_or_refusal(Params(), types, graph)
    if pipe is None:
        return
    codes = data.draw(input_codes(16))
    same_as_reference(pipe, [(int(a), int(b)) for a, b in codes])


def test_every_cell_op_has_a_lowering_and_every_primitive_is_read() -> None:
    """The op set the graph knows is the set the lowering lowers (a new op without a lowering
    fails here), and every primitive a program holds is one of ir.PRIMS."""
    lowered = {Op.MUL, Op.ADD, Op.SUB, Op.MIN, Op.MAX, Op.CLAMP, Op.NEG, Op.ABS, Op.SELECT,
               Op.TVAL, Op.TDELTA, Op.TFRAC, Op.LT, Op.LE, Op.GT, Op.GE, Op.EQ, Op.NE,
               Op.AND, Op.OR, Op.NOT}
    assert {op for op in Op if op not in SOURCES} == lowered
    pipe = Pipeline(load_config(None, "smc_fc"))
    kinds = {type(p) for prog in ir.programs(pipe.netlist) for p in prog.prims}
    assert kinds <= set(ir.PRIMS)
    for prog in ir.programs(pipe.netlist):
        for p in prog.prims:
            ir.reads(p)  # exhaustive: assert_never on a primitive it does not know


def test_a_planted_lowering_defect_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    """min lowered as max and max as min: the reference sees it."""
    from fxp_bilateral.config import Config
    from fxp_bilateral.model.builder import GraphBuilder

    b = GraphBuilder()
    b.input("u0", 16)
    b.input("u1", 16)
    b.output("y0", Op.MAX, "u0", "u1", bits=16)
    b.output("y1", Op.MIN, "u0", "u1", bits=16)
    pipe = Pipeline(Config(params=Params(), types={}, source="minmax"), graph=b.build(
        ["y0", "y1"]))
    codes = [(int(a), int(c)) for a, c in stress_codes(300, seed=4)]
    same_as_reference(pipe, codes)
    true = ir._operation

    def planted(nl: Any, c: Any) -> list[ir.Prim]:
        out = true(nl, c)
        if c.op in (Op.MIN, Op.MAX):
            sel = out[-1]
            assert isinstance(sel, ir.Select)
            out[-1] = ir.Select(sel.dst, sel.cond, sel.b, sel.a)
        return out

    monkeypatch.setattr(ir, "_operation", planted)
    ir._lowered.clear()
    try:
        with pytest.raises(AssertionError):
            same_as_reference(pipe, codes)
    finally:
        ir._lowered.clear()
