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
from fxp_bilateral.netlist.netlist import Cell
from fxp_bilateral.netlist.timing import cell_levels, prim_levels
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
    lowered = {Op.MUL, Op.ADD, Op.SUB, Op.MIN, Op.MAX, Op.CLAMP, Op.NEG, Op.ABS, Op.SIGN,
               Op.SELECT, Op.TVAL, Op.TDELTA, Op.TFRAC, Op.SEG, Op.LT, Op.LE, Op.GT, Op.GE,
               Op.EQ, Op.NE, Op.AND, Op.OR, Op.NOT}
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


def every_op_pipeline(dsp: int = 0) -> Pipeline:
    """A controller with every cell op: sums, products, negation, clamp, abs, min, max,
    select, the six comparisons, and/or/not, and a look-up table."""
    from fxp_bilateral.config import Config
    from fxp_bilateral.model.builder import GraphBuilder

    b = GraphBuilder()
    b.input("u0", 16)
    b.input("u1", 16)
    b.const("k", 0.75)
    b.const("lim", 900.0)
    b.op("s", Op.ADD, "u0", "u1")
    b.op("d", Op.SUB, "u0", "u1")
    b.op("p", Op.MUL, "k", "s")
    b.op("n", Op.NEG, "d")
    b.op("c", Op.CLAMP, "p", "lim")
    b.op("a", Op.ABS, "d")
    b.op("lo", Op.MIN, "a", "c")
    b.op("hi", Op.MAX, "n", "lo")
    cmps = [b.op(f"c{op.value}", op, "s", "d") for op in (Op.LT, Op.LE, Op.GT, Op.GE, Op.EQ,
                                                         Op.NE)]
    b.op("both", Op.AND, cmps[0], cmps[1])
    b.op("any", Op.OR, cmps[2], cmps[3])
    b.op("neither", Op.NOT, "any")
    b.op("pick", Op.SELECT, "both", "hi", "lo")
    b.lut("t", "d", [0.5, -1.0, 2.0, 0.25], -2000.0, 2000.0)
    b.op("m", Op.SELECT, "neither", "t", "pick")
    b.output("y0", Op.ADD, "m", "u1", bits=16)
    b.output("y1", Op.SUB, "pick", "u0", bits=16)  # eq, ne: read by nothing (still lowered)
    p = Params()
    p = dataclasses.replace(p, hardware=dataclasses.replace(p.hardware, dsp=dsp))
    return Pipeline(Config(params=p, types={}, source="every-op"), graph=b.build(["y0", "y1"]))


def spellings(pipe: Pipeline) -> dict[str, list[object]]:
    """Every back-end's spelling of every cell program of the pipeline's netlist."""
    from fxp_bilateral.targets.c import CEmitter
    from fxp_bilateral.targets.hdl import HdlPlan
    from fxp_bilateral.targets.hls import HlsEmitter
    from fxp_bilateral.targets.rtl_build import cell_statements

    nl = pipe.netlist
    progs = ir.programs(nl)
    c, h = CEmitter(nl), HlsEmitter(nl)
    plan = HdlPlan(nl, pipe.target_options, pipe.target_options.max_levels)
    return {"python": [ir_python.run(nl, [(1, 2), (-300, 7)])],
            "c": [c.cell(p) for p in progs], "hls": [h.cell(p) for p in progs],
            "hdl": [cell_statements(plan, cp) for cp in plan.cells],
            "timing": [cell_levels(p) for p in progs]}


@pytest.mark.parametrize("dsp", [0, 1])
def test_every_primitive_has_a_spelling_in_every_back_end(dsp: int) -> None:
    """The controller with every op holds every primitive; C, HLS C++, the HDL (parallel and
    on a shared multiplier) and the Python spelling render all of them, and the Python one
    equals the reference on it."""
    pipe = every_op_pipeline(dsp)
    kinds = {type(p) for prog in ir.programs(pipe.netlist) for p in prog.prims}
    assert kinds == set(ir.PRIMS)
    assert all(spellings(pipe).values())
    same_as_reference(pipe, [(int(a), int(b)) for a, b in stress_codes(600, seed=9)])


def test_the_timing_model_reads_the_levels_off_the_programs() -> None:
    """A cell's levels are the longest path through its program (netlist/timing.py's module
    doc, counted by hand there): one per adder, comparison, select, gate or ROM read, none
    for wiring and constants, plus the quantizer's bias and saturation."""
    pipe = every_op_pipeline()
    op_levels = {"s": 1, "d": 1, "p": 0, "n": 1, "c": 3, "a": 2, "lo": 2, "hi": 2, "both": 1,
                 "any": 1, "neither": 1, "pick": 1, "clt": 1, "cge": 1, "t_v": 7, "t_f": 7}
    progs = {p.name: p for p in ir.programs(pipe.netlist)}
    for name, want in op_levels.items():
        prims = progs[name].prims
        quantizer = sum(prim_levels(q) for q in prims if isinstance(q, (ir.RoundTo, ir.FitTo)))
        assert cell_levels(progs[name]) == want + quantizer, name
    pick = progs["pick"]  # its rounding adds a bias and its fit saturates: one level each
    assert isinstance(pick.cell, Cell) and pick.cell.bias is not None
    assert [prim_levels(q) for q in pick.prims[-2:]] == [1, 1]


def test_a_primitive_without_a_spelling_fails_every_back_end(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A primitive no back-end knows (planted in a program) stops every spelling."""
    @dataclasses.dataclass(frozen=True)
    class Unknown:
        dst: ir.Tmp

    pipe = every_op_pipeline()
    true = ir.program

    def planted(nl: Any, c: Any) -> ir.CellProgram:
        p = true(nl, c)
        return ir.CellProgram(p.cell, (Unknown(ir.Tmp("x", c.name, c.out)), *p.prims))  # type: ignore[arg-type]

    monkeypatch.setattr(ir, "program", planted)
    ir._lowered.clear()
    try:
        from fxp_bilateral.targets.c import CEmitter
        from fxp_bilateral.targets.hdl import HdlPlan
        from fxp_bilateral.targets.hls import HlsEmitter
        from fxp_bilateral.targets.rtl_build import cell_statements

        nl = pipe.netlist
        prog = ir.programs(nl)[0]

        def hdl() -> None:  # the plan reads every program (its names), then a cell's
            plan = HdlPlan(nl, pipe.target_options, pipe.target_options.max_levels)
            cell_statements(plan, plan.cells[0])

        for spell in (lambda: CEmitter(nl).cell(prog), lambda: HlsEmitter(nl).cell(prog), hdl,
                      lambda: ir_python.run(nl, [(1, 2)]), lambda: cell_levels(prog),
                      lambda: prim_levels(prog.prims[0])):
            with pytest.raises(AssertionError):
                spell()
    finally:
        ir._lowered.clear()
