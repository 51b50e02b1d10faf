"""The nonlinear cells (comparisons, Booleans, select, abs, min/max, the look-up table): the
builder's refusals, their exact semantics at the corner cases held against hand-computed
values and the independent reference evaluator, the float engine against the float
reference, and every target bit-exact on graphs built for the corner cases — each testbench
shown failing on a corrupted vector."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fxp_bilateral.config import Config
from fxp_bilateral.controllers import GraphError
from fxp_bilateral.engines.reference import fixed_run, float_run
from fxp_bilateral.engines.sim import FloatController, open_loop
from fxp_bilateral.errors import UserError
from fxp_bilateral.fixedpoint.design import resolve_design
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, Op
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline

from .conftest import need_ap_types, need_tool
from .helpers import check_every_testbench, open_loop_set

MIN16, MAX16 = -32768, 32767


def two_inputs() -> GraphBuilder:
    b = GraphBuilder()
    b.input("in_a", 16)
    b.input("in_b", 16)
    return b


# --- the builder ------------------------------------------------------------------------------
@pytest.mark.parametrize("make, message", [
    (lambda b: b.op("s", Op.SELECT, "in_a", "in_a", "in_b"),
     "operand 1 (in_a) is a number where a Boolean is needed"),
    (lambda b: (b.op("c", Op.LT, "in_a", "in_b"), b.op("x", Op.ADD, "c", "in_a")),
     "operand 1 (c) is a Boolean where a number is needed"),
    (lambda b: (b.op("c", Op.LT, "in_a", "in_b"), b.op("x", Op.AND, "c", "in_a")),
     "operand 2 (in_a) is a number where a Boolean is needed"),
    (lambda b: b.op("x", Op.NOT, "in_a"), "is a number where a Boolean is needed"),
    (lambda b: b.lut("t", "in_a", [1.0], 0.0, 1.0), "at least 2 values"),
    (lambda b: b.lut("t", "in_a", [1.0, math.nan], 0.0, 1.0), "value 1 is nan, not finite"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0], 1.0, 1.0), "must be below x_max"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0], 2.0, -1.0), "must be below x_max"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0], 0.0, math.inf), "x_max = inf is not finite"),
    (lambda b: b.op("x", Op.TVAL, "in_a", "in_b"), "part of lut()"),
    (lambda b: b.op("x", Op.SELECT, "in_a", "in_b"), "select takes 3 operands, got 2"),
])
def test_builder_refuses_a_wrong_kind_or_table(make: Any, message: str) -> None:
    b = two_inputs()
    with pytest.raises(GraphError, match=re.escape(message)) as e:
        make(b)
        b.output("y", Op.ADD, "in_a", "in_b", bits=16)
        b.output("z", Op.ADD, "in_a", "in_b", bits=16)
        b.build(["y", "z"])
    assert "\n" not in str(e.value)


def test_a_boolean_output_and_a_typed_boolean_are_refused() -> None:
    b = two_inputs()
    b.output("y", Op.LT, "in_a", "in_b", bits=16)
    with pytest.raises(GraphError, match="output y is a Boolean"):
        b.build(["y"])
    b = two_inputs()
    b.op("c", Op.LT, "in_a", "in_b")
    b.const("one", 1.0)
    b.op("s", Op.SELECT, "c", "in_a", "one")
    b.output("y", Op.ADD, "s", "in_b", bits=16)
    g = b.build(["y"])
    with pytest.raises(UserError, match="'c' is a Boolean"):
        resolve_design(g, {"nodes": {"c": "<±8,2>"}}, "t.toml", float_ranges=lambda: {})


# --- exact semantics at the corners --------------------------------------------------------------
def corner_graph() -> Graph:
    """Every new cell on the corner cases of its semantics (types in CORNER_TYPES)."""
    b = two_inputs()
    b.const("half", 0.5)
    b.const("zero", 0.0)
    b.op("ha", Op.MUL, "half", "in_a")  # in_a / 2: one fraction bit more than in_b
    for op in (Op.LT, Op.LE, Op.GT, Op.GE, Op.EQ, Op.NE):
        b.op(f"c_{op.value}", op, "ha", "in_b")  # ties when in_a = 2·in_b
    b.const("tiny", 2.0**-20)
    b.op("fine", Op.MUL, "tiny", "in_b")  # a narrow word with many fraction bits
    b.op("c_z", Op.LT, "zero", "fine")  # the 18-bit constant 0 aligned into a narrower word
    b.op("both", Op.AND, "c_le", "c_ge")  # = c_eq
    b.op("either", Op.OR, "c_lt", "c_gt")  # = c_ne
    b.op("neither", Op.NOT, "either")
    b.delay("eq_prev", "both")  # a register of a Boolean
    b.op("ab_sat", Op.ABS, "in_a")  # |−32768| does not fit <±16,16>: saturates
    b.op("ab_wrap", Op.ABS, "in_a")  # … or wraps to −32768
    b.op("mn", Op.MIN, "ha", "in_b")
    b.op("mx", Op.MAX, "ha", "in_b")
    b.op("sel", Op.SELECT, "neither", "ha", "in_b")  # a <±17,16> and a <±16,16> into <±20,19>
    b.op("pos", Op.AND, "eq_prev", "c_z")
    b.op("sel_p", Op.SELECT, "pos", "mx", "zero")
    b.lut("tp", "in_a", [3.0, -1.5, 0.25, 7.0, -4.0], -1024.0, 1024.0)  # grid step 512: exact
    b.lut("tn", "in_b", [0.0, 1.0, 4.0, 9.0], -3000.0, 3000.0)  # step 2000: k = 1/2000
    b.op("s1", Op.ADD, "ab_sat", "ab_wrap")
    b.op("s2", Op.ADD, "mn", "sel")
    b.op("s3", Op.ADD, "tp", "tn")
    b.op("s4", Op.ADD, "s3", "sel_p")
    b.op("s5", Op.ADD, "s1", "s2")
    b.output("out_a", Op.ADD, "s5", "s4", bits=16)
    b.output("out_b", Op.SUB, "tp", "mx", bits=16)
    return b.build(["out_a", "out_b"], title="corner cases of the nonlinear cells")


CORNER_TYPES: dict[str, Any] = {
    "default": {"wl": 24, "const_wl": 18},
    "nodes": {
        "ha": "<±17,16>", "ab_sat": "<±16,16>", "fine": "<±12,-8>",
        "ab_wrap": {"type": "<±16,16>", "overflow": "wrap"},
        "mn": "<±20,19>", "mx": {"type": "<+18,17>", "round": "truncate"},
        "sel": {"type": "<±20,19>", "round": "half-up"}, "sel_p": "<±20,19>",
        "tp_t": "<±16,4>", "tn_t": "<±20,4>", "tp_v": "<±12,4>", "tp_d": "<±14,5>",
        "tp_f": "<+12,1>", "tp_p": "<±24,6>", "tp": {"type": "<±14,5>", "round": "truncate"},
        "tn_v": "<±12,5>", "tn_d": "<±12,4>", "tn_f": "<±13,1>", "tn_p": "<±20,5>",
        "tn": "<±20,6>", "s1": "<±20,19>", "s2": "<±22,20>", "s3": "<±20,7>",
        "s4": "<±24,20>", "s5": "<±24,22>", "tp_dx": "<±20,17>", "tn_dx": "<±20,17>"}}

#: the corner inputs: ties of in_a/2 against in_b, the most negative code, the tables' grid
#: points and their neighbours, outside the grids, and a random tail
CORNER_CODES = np.array(
    [(0, 0), (2, 1), (3, 1), (1, 1), (-2, -1), (-3, -1), (MIN16, MIN16), (MIN16, -16384),
     (MAX16, MAX16), (MAX16, 16383), (-1024, -3000), (-1023, -2999), (-1025, -3001),
     (-512, -1000), (-513, 1000), (0, 0), (511, 999), (512, 1000), (1023, 2999),
     (1024, 3000), (1025, 3001), (20000, -20000), (-20000, 20000), (MIN16, MAX16)]
    + [tuple(x) for x in np.random.default_rng(4).integers(MIN16, MAX16, size=(120, 2))],
    dtype=np.int64)


def corner_pipe(params: Params | None = None) -> Pipeline:
    return Pipeline(Config(params=params or Params(), types=CORNER_TYPES, source="t.toml"),
                    graph=corner_graph())


def test_the_corner_cases_by_hand() -> None:
    """What each cell gives at its corners, computed by hand from the semantics."""
    pipe = corner_pipe()
    d = pipe.design
    codes = [(int(a), int(b)) for a, b in CORNER_CODES]
    probe: dict[str, list[float]] = {n: [] for n in ("c_lt", "c_le", "c_eq", "c_ne", "c_gt",
                                                      "c_ge", "ab_sat", "ab_wrap", "tp_v",
                                                      "tp_f", "tp")}
    float_run(d.graph, codes[:21], probe)
    # ties: in_a = 2·in_b → in_a/2 == in_b exactly, at different fraction bits
    assert [probe["c_eq"][k] for k in (0, 1, 3, 4)] == [1.0, 1.0, 0.0, 1.0]
    assert [probe["c_le"][k] for k in (1, 2)] == [1.0, 0.0]  # 1 <= 1, 1.5 > 1
    for k in range(21):
        lt, le, eq = probe["c_lt"][k], probe["c_le"][k], probe["c_eq"][k]
        assert le == max(lt, eq) and probe["c_ne"][k] == 1.0 - eq
        assert probe["c_gt"][k] == 1.0 - le and probe["c_ge"][k] == 1.0 - lt
    # the fixed point: |−32768| saturates to 32767 and wraps to −32768, each flagged
    nl = lower(d)
    reg = fixed_run(d, codes[6:7])[1]
    assert reg.overflow_counts.get("ab_sat") == 1 and reg.overflow_counts.get("ab_wrap") == 1
    raw = {}
    for name in ("ab_sat", "ab_wrap"):
        raw[name] = _node_raw(d, codes[6:7], name)
    assert raw == {"ab_sat": MAX16, "ab_wrap": MIN16}
    # table tp: grid points −1024, −512, 0, 512, 1024 → entries exactly; beyond: the ends
    assert [probe["tp"][k] for k in (10, 13, 15, 17, 19)] == [3.0, -1.5, 0.25, 7.0, -4.0]
    assert probe["tp"][12] == 3.0 and probe["tp"][20] == -4.0  # held outside
    assert probe["tp_f"][19] == 1.0 and probe["tp_v"][19] == 7.0  # at the top: i = N − 2, f = 1
    fixed_tp = [_node_raw(d, codes[:k + 1], "tp") * float(d.fx("tp").lsb) for k in (10, 15, 19)]
    assert fixed_tp == [3.0, 0.25, -4.0]
    assert nl.cell("tp_f").index is not None and nl.cell("tp_f").index.lim == 4 << 12


def _node_raw(d: Any, codes: list[tuple[int, int]], name: str) -> int:
    """A node's raw value at the last of ``codes`` (the independent reference)."""
    _, st = fixed_run(d, codes)
    return int(st.values[name])


def test_engines_equal_the_reference_on_the_corners() -> None:
    """Compiled int64 and exact Python-integer engines = the node-by-node reference, bit for
    bit (outputs, flags' first steps); the float engine = the float reference."""
    for wl in (24, 40):  # 40: intermediates beyond 64 bits, the exact path
        types = {**CORNER_TYPES, "default": {"wl": wl, "const_wl": 18}}
        pipe = Pipeline(Config(types=types, source="t.toml"), graph=corner_graph())
        d = pipe.design
        nl = lower(d)
        codes = CORNER_CODES.astype(np.int32) if nl.fits_int64 else CORNER_CODES
        out, oc, of, _ = open_loop(d, [codes])
        ref, st = fixed_run(d, [(int(a), int(b)) for a, b in CORNER_CODES])
        assert np.array_equal(out[0], np.array(ref))
        first = {n.name: int(k) for n, k in zip(d.graph.quantized, of[0], strict=True)
                 if k >= 0}
        assert first == st.overflow_first and "ab_wrap" in first
    fo, _, _, _ = open_loop(FloatController(corner_graph()), [CORNER_CODES.astype(np.int32)])
    fr = float_run(corner_graph(), [(int(a), int(b)) for a, b in CORNER_CODES])
    assert np.array_equal(fo[0], np.array(fr))


def test_the_corner_design_netlist() -> None:
    """Alignment, Boolean words and the table's index words as the rules say."""
    nl = lower(corner_pipe().design)
    lt = nl["c_lt"]
    assert lt.op is Op.LT and [o.shift for o in lt.operands] == [0, 1]  # in_b to F = 1
    assert nl.word("both").width == 1 and nl.word("eq_prev").width == 1
    sel = nl.cell("sel")
    assert [o.shift for o in sel.operands] == [0, 0, 1] and sel.exact.frac == 1
    assert nl.cell("ab_sat").check is not None and nl.cell("mx").out.signed is False
    assert nl.cell("tp_v").index is not None and nl.table("tp_tab").n == 5
    assert nl.n_flags == len([c for c in nl.cells])  # Booleans have no flag


# --- every target ------------------------------------------------------------------------------
@pytest.mark.parametrize("dsp", [0, 1])
def test_every_target_is_bit_exact_on_the_corners_and_fails_a_corrupted_vector(
        dsp: int, tmp_path: Path) -> None:
    for t in ("gcc", "g++", "verilator", "iverilog", "vvp", "ghdl", "make"):
        need_tool(t)
    need_ap_types()
    p = Params()
    import dataclasses

    p = dataclasses.replace(p, hardware=dataclasses.replace(p.hardware, dsp=dsp))
    pipe = corner_pipe(p)
    vs = open_loop_set(pipe, "corners", CORNER_CODES)
    names = ["c", "hls", "verilog", "vhdl"] if dsp == 0 else ["verilog", "vhdl"]
    check_every_testbench(pipe, names, vs, tmp_path, bad_out=30, bad_flag=5)


def test_the_hardware_report_lists_each_tables_roms() -> None:
    """tp: 5 entries, tn: 4, both 18-bit words (const_wl); the entry and step reads are ROMs
    of N − 1 words at the reading cell's exact width, the fraction reads none."""
    from fxp_bilateral.targets.hw_report import rom_rows

    nl = corner_pipe().netlist
    rows = {r["table"]: r for r in rom_rows(nl)}
    assert {k: {x: v for x, v in r.items() if x != "rom_bits"} for k, r in rows.items()} == {
        "tp_tab": {"table": "tp_tab", "entries": 5, "width": 18, "reads": ["tp_v", "tp_d"],
                   "words_per_read": 4, "kind": "LUT ROM",
                   "roms": {"rom_tp_v": ["tp_v"], "rom_tp_d": ["tp_d"]}},
        "tn_tab": {"table": "tn_tab", "entries": 4, "width": 18, "reads": ["tn_v", "tn_d"],
                   "words_per_read": 3, "kind": "LUT ROM",
                   "roms": {"rom_tn_v": ["tn_v"], "rom_tn_d": ["tn_d"]}}}
    # the ROM words are the reading cells' exact words, as the HDL declares them
    assert rows["tp_tab"]["rom_bits"] == {"tp_v": nl.cell("tp_v").exact.width,
                                          "tp_d": nl.cell("tp_d").exact.width}
