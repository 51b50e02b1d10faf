"""The cells added in the netlist alone — ``sign`` (−1, 0 or +1 of a number) and the look-up
table on non-uniform breakpoints (the segment cell): their semantics at the corners by hand,
the float and every bit-accurate engine against the independent reference, every target bit-
exact (each testbench failing on a corrupted vector), gate level, the linearization, the
hardware report, and a user's friction-compensated PD controller through the design flow."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fxp_bilateral.analysis.linear import constant_values, controller_ss
from fxp_bilateral.config import Config
from fxp_bilateral.engines.reference import fixed_run, float_run
from fxp_bilateral.engines.sim import FloatController, open_loop
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, GraphError, IoFormat, Node, Op
from fxp_bilateral.netlist.ir import programs, roms
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.writer import render_target

from .conftest import need_tool
from .helpers import check_every_testbench, open_loop_set
from .test_fuzz import model_outputs, need_every_tool, with_dsp

MIN16, MAX16 = -32768, 32767


def _inputs() -> GraphBuilder:
    b = GraphBuilder()
    b.input("in_a", 16)
    b.input("in_b", 16)
    return b


def same_as_the_references(pipe: Pipeline, wide: bool, codes: np.ndarray) -> None:
    """The table interpreter and the graph and design kernels (int64, or past 64 bits: double
    words or Python integers) = the reference, outputs and flags; the float engine = the float
    reference."""
    assert pipe.netlist.fits_int64 is not wide
    model_outputs(pipe, codes, ("graph", "design"))
    fo, _, _, _ = open_loop(FloatController(pipe.graph), [codes.astype(np.int32)])
    fr = float_run(pipe.graph, [(int(a), int(b)) for a, b in codes])
    assert np.array_equal(fo[0], np.array(fr))


def every_target(pipe: Pipeline, codes: np.ndarray, dsp: int, tmp: Path, bad_out: int,
                 bad_flag: int) -> None:
    """Every target's every testbench on the design's open-loop vectors (C and HLS with the
    parallel datapath only), each failing on a corrupted code and flag."""
    need_every_tool()
    need_tool("make")
    names = ["c", "hls", "verilog", "vhdl"] if dsp == 0 else ["verilog", "vhdl"]
    check_every_testbench(pipe, names, open_loop_set(pipe, "cells", codes), tmp,
                          bad_out=bad_out, bad_flag=bad_flag)


# --- sign -------------------------------------------------------------------------------------
def sign_graph(wide: bool = True) -> Graph:
    """sign() of words with fraction bits, unsigned, coarse and (``wide``) a 64-bit one whose
    exact product is 128 bits, into types that shift it left, round it away, saturate it and
    wrap it; friction compensation F_c·sign(v)."""
    b = _inputs()
    b.const("half", 0.5)
    b.const("zero", 0.0)
    b.const("f_c", 0.09)
    b.op("ha", Op.MUL, "half", "in_a")  # one fraction bit: ±0.5 is not 0
    b.op("sa", Op.SIGN, "in_a")  # <±4,2>: 2 fraction bits (raw ±4)
    b.op("sh", Op.SIGN, "ha")
    b.op("mx", Op.MAX, "in_b", "zero")  # an unsigned word
    b.op("su", Op.SIGN, "mx")
    b.op("sq", Op.MUL, "ha", "ha")  # a 34-bit word, its square's exact word beyond 64 bits
    if wide:
        b.op("sq2", Op.MUL, "sq", "sq")
    b.op("s2", Op.SIGN, "sq2" if wide else "sq")
    b.op("sc", Op.SIGN, "in_b")  # <±6,8>: −2 fraction bits, ±1 rounds to 0
    b.op("ss", Op.SIGN, "in_b")  # <+2,1>: −1 saturates to 0
    b.op("sw", Op.SIGN, "in_b")  # <+2,1> wrap: −1 (raw −2) wraps to 1.0 (raw 2)
    b.op("fc", Op.MUL, "f_c", "sh")  # F_c·sign(v) without a select
    b.op("t1", Op.ADD, "sa", "su")
    b.op("t2", Op.ADD, "ss", "sw")
    b.op("t3", Op.SUB, "t1", "t2")
    b.op("t4", Op.ADD, "t3", "sc")
    b.op("t5", Op.ADD, "t4", "s2")
    b.const("gain", 1000.0)
    b.output("out_a", Op.MUL, "gain", "t5", bits=16)
    b.op("t6", Op.ADD, "fc", "ha")
    b.output("out_b", Op.ADD, "t6", "sh", bits=16)
    return b.build(["out_a", "out_b"], title="sign() at its corners")


def sign_types() -> dict[str, Any]:
    return {"default": {"wl": 24, "const_wl": 18},
            "nodes": {"ha": "<±17,16>", "sa": "<±4,2>", "mx": "<+16,16>", "sq": "<±34,32>",
                      "sq2": "<±64,64>", "sc": "<±6,8>", "ss": "<+2,1>",
                      "sw": {"type": "<+2,1>", "overflow": "wrap"}}}


def sign_pipe(params: Params | None = None, wide: bool = True) -> Pipeline:
    types = sign_types()
    if not wide:
        del types["nodes"]["sq2"]
    return Pipeline(Config(params=params or Params(), types=types, source="t.toml"),
                    graph=sign_graph(wide))


#: zero, ±1 (ha = ±0.5), the rails, a sign change per step, a random tail
SIGN_CODES = np.array(
    [(0, 0), (1, 1), (-1, -1), (2, -2), (-2, 2), (MIN16, MIN16), (MAX16, MAX16), (0, 1),
     (1, 0), (-1, 0), (0, -1)]
    + [tuple(x) for x in np.random.default_rng(5).integers(MIN16, MAX16, size=(100, 2))]
    + [(0, 0)] * 3, dtype=np.int64)


def _raw(pipe: Pipeline, codes: list[tuple[int, int]], name: str) -> int:
    _, st = fixed_run(pipe.design, codes)
    return int(st.values[name])


def test_sign_by_hand() -> None:
    """−1, 0, +1 in float; in fixed point shifted into the node's fraction bits, rounded away
    by a coarse type, saturated and wrapped by an unsigned one (each flagged)."""
    pipe = sign_pipe()
    codes = [(int(a), int(b)) for a, b in SIGN_CODES[:11]]
    probe: dict[str, list[float]] = {n: [] for n in ("sa", "sh", "su", "sc", "fc")}
    float_run(pipe.graph, codes, probe)
    assert probe["sa"] == [0.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0, 0.0, 1.0, -1.0, 0.0]
    assert probe["sh"] == probe["sa"]  # ±0.5 is not 0
    assert probe["su"] == [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    assert probe["fc"] == [0.09 * s for s in probe["sa"]]
    # fixed point: sa's raw at 2 fraction bits, sc rounded to 0, ss saturated, sw wrapped
    for k, (sa, sc, ss, sw) in {1: (4, 0, 2, 2), 2: (-4, 0, 0, 2), 0: (0, 0, 0, 0)}.items():
        got = tuple(_raw(pipe, codes[:k + 1], n) for n in ("sa", "sc", "ss", "sw"))
        assert got == (sa, sc, ss, sw), k
    _, st = fixed_run(pipe.design, codes[:3])
    assert st.overflow_first == {"ss": 2, "sw": 2}  # −1 leaves <+2,1> at step 2 only
    # the cell's program: a comparison with 0 in the operand's own word, selects of −1, 0, 1
    prog = {p.name: p for p in programs(pipe.netlist)}["su"]
    assert [type(p).__name__ for p in prog.prims] == [
        "Align", "Compare", "Compare", "Select", "Select", "RoundTo", "FitTo"]
    assert pipe.netlist.cell("su").exact.width == 2


@pytest.mark.parametrize("wide", [False, True])
def test_sign_engines_equal_the_reference(wide: bool) -> None:
    """The table interpreter and the graph and design kernels (int64; double words or Python
    integers for sq2's 128-bit product) = the reference, outputs and flags; the float engine
    = the float reference."""
    same_as_the_references(sign_pipe(wide=wide), wide, SIGN_CODES)


@pytest.mark.parametrize("dsp, wide", [(0, True), (0, False), (1, True)])
def test_sign_every_target_is_bit_exact_and_fails_a_corrupted_vector(
        dsp: int, wide: bool, tmp_path: Path) -> None:
    every_target(sign_pipe(with_dsp(Params(), dsp), wide), SIGN_CODES, dsp, tmp_path,
                 bad_out=2, bad_flag=2)


def test_sign_is_linearized_as_its_constant() -> None:
    """At an operating point sign is the constant it has there (slope 0): out_b = fc + ha +
    sh depends on in_a through ha alone (0.5 per code: D = 0.5), whatever the sign."""
    g = sign_graph()
    consts = constant_values(g, None)
    for a in (-3.0, 3.0):
        probe: dict[str, list[float]] = {n.name: [] for n in g}
        float_run(g, [(int(a), 0)], probe)
        at = {n: v[-1] for n, v in probe.items()}
        ss = controller_ss(g, consts, at=at)
        i_b = ss.outputs.index("out_b")
        assert ss.D[i_b, ss.inputs.index("in_a")] == 0.5
        assert ("sh", f"constant {np.sign(a):+.0f}") in ss.linearized


# --- non-uniform tables ---------------------------------------------------------------------
#: a Stribeck-like curve on uneven breakpoints, and a short one (3 points)
XS = (-1000.0, -10.0, 0.0, 7.5, 30000.0)
YS = (0.0, 1.0, 4.0, 9.0, 2.0)


def curve_graph(wide: bool = False) -> Graph:
    """Two tables on breakpoints (one read through a 64-bit word with 44 fraction bits when
    ``wide``: its comparisons past 64 bits) and, for comparison, the two-point one (the
    uniform grid)."""
    b = _inputs()
    b.lut("fr", "in_a", YS, breakpoints=XS)
    x = "in_b"
    if wide:
        b.const("one", 1.0)
        x = b.op("xb", Op.MUL, "one", "in_b")
    b.lut("g", x, [1.0, -1.0, 3.0], breakpoints=[-2.0, 0.0, 5.0])
    b.lut("two", "in_a", [1.0, 3.0], breakpoints=[-4.0, 4.0])
    b.const("k", 1000.0)
    b.op("sum", Op.ADD, "g", "two")
    b.output("out_a", Op.MUL, "k", "fr", bits=16)
    b.output("out_b", Op.MUL, "k", "sum", bits=16)
    return b.build(["out_a", "out_b"], title="tables on breakpoints")


def curve_pipe(params: Params | None = None, wide: bool = False) -> Pipeline:
    nodes = {"xb": "<±64,20>", "fr_sl": "<±30,1>"} if wide else {"fr_sl": "<±30,1>"}
    return Pipeline(Config(params=params or Params(), types={
        "default": {"wl": 24, "const_wl": 18}, "nodes": nodes}, source="t.toml"),
        graph=curve_graph(wide))


#: each breakpoint, one code either side, beyond both ends, the rails, a random tail
CURVE_CODES = np.array(
    [(x + d, y) for x, y in zip((-1000, -10, 0, 8, 30000), (-2, 0, 5, -1, 1), strict=True)
     for d in (-1, 0, 1)]
    + [(-2000, -3), (-5, 6), (MIN16, MIN16), (MAX16, MAX16), (-4, -4), (4, 4), (0, 0)]
    + [tuple(x) for x in np.random.default_rng(6).integers(MIN16, MAX16, size=(100, 2))],
    dtype=np.int64)


@pytest.mark.parametrize("make, message", [
    (lambda b: b.lut("t", "in_a", [1.0, 2.0], 0.0, 1.0, breakpoints=[0.0, 1.0]),
     "give breakpoints or x_min and x_max, not both"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0, 3.0], breakpoints=[0.0, 1.0]),
     "2 breakpoints for 3 values"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0, 3.0], breakpoints=[0.0, 1.0, 1.0]),
     "breakpoint 2 (1) is not above breakpoint 1 (1)"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0, 3.0], breakpoints=[0.0, math.nan, 1.0]),
     "breakpoint 1 is nan, not finite"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0, 3.0]), "give x_min and x_max"),
    (lambda b: b.lut("t", "in_a", [1.0, 2.0, 3.0], breakpoints=[0.0, 1e-300, 1.0]),
     "a slope beyond 2^100"),
])
def test_the_builder_refuses_bad_breakpoints(make: Any, message: str) -> None:
    with pytest.raises(GraphError, match=re.escape(message)) as e:
        make(_inputs())
    assert "\n" not in str(e.value)


def test_a_segment_on_unordered_breakpoints_is_refused() -> None:
    """A graph written without the builder: SEG's breakpoints must increase."""
    nodes = (Node("x", Op.INPUT, io=IoFormat(16)), Node("y", Op.INPUT, io=IoFormat(16)),
             Node("xs", Op.TABLE, table=(0.0, 2.0, 1.0)), Node("i", Op.SEG, ("x", "xs")),
             Node("o1", Op.ADD, ("i", "y"), io=IoFormat(16)),
             Node("o2", Op.ADD, ("i", "x"), io=IoFormat(16)))
    with pytest.raises(GraphError, match="breakpoints xs must be 3 or more, strictly"):
        Graph(nodes, ("o1", "o2"))


def test_tables_on_breakpoints_by_hand() -> None:
    """The segment is the last breakpoint at or below x; the value is exact at every
    breakpoint, the straight line between and the end values beyond (float); the fixed
    point's segments equal the float's (the breakpoints exact in their type) and its values
    lie within the types' quantization; the two-point table is the uniform grid."""
    pipe = curve_pipe()
    codes = [(int(a), int(b)) for a, b in CURVE_CODES[:22]]
    names = ("fr", "fr_i", "g", "g_i", "two")
    probe: dict[str, list[float]] = {n: [] for n in names}
    float_run(pipe.graph, codes, probe)
    assert probe["fr_i"][:15] == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 3, 3]
    assert [probe["fr"][k] for k in (1, 4, 7)] == [0.0, 1.0, 4.0]  # at breakpoints 0 … 2
    assert probe["fr"][13] == pytest.approx(2.0, abs=1e-12)  # the last breakpoint …
    assert probe["fr"][14] == probe["fr"][13] and probe["fr"][15] == 0.0  # … and beyond
    assert probe["fr"][8] == pytest.approx(4.0 + 5.0 / 7.5)  # between 0 and 7.5: slope 2/3
    # g at −2, 0, 5 (its breakpoints), −1 and 1: the values, then −1 + (1 − 0)·4/5
    assert [probe["g"][k] for k in (0, 3, 6, 9, 12)] == pytest.approx([1, -1, 3, 0, -0.2])
    assert [probe["g_i"][k] for k in (0, 3, 6, 9, 12)] == [0, 1, 1, 0, 1]
    assert "two_i" not in {n.name for n in pipe.graph}  # two breakpoints: the uniform grid
    assert probe["two"][19] == 1.0  # x = −4: the end
    d = pipe.design
    for k in range(len(codes)):
        _, st = fixed_run(d, codes[:k + 1])
        assert st.values["fr_i"] * d.fx("fr_i").lsb == probe["fr_i"][k], k
        got = float(st.values["fr"] * d.fx("fr").lsb)
        assert abs(got - probe["fr"][k]) < 2e-3, (k, got, probe["fr"][k])
    # the program: N − 2 comparisons, a tree of N − 2 selects ⌈log2(N − 1)⌉ deep
    prog = {p.name: p for p in programs(pipe.netlist)}["fr_i"]
    kinds = [type(p).__name__ for p in prog.prims]
    assert kinds == ["Align", *["Compare"] * 3, *["Select"] * 3, "RoundTo", "FitTo"]
    from fxp_bilateral.netlist.timing import cell_levels, prim_levels

    progs = {p.name: p for p in programs(pipe.netlist)}
    for name, depth in (("fr_i", 1 + 2), ("g_i", 1 + 1)):  # the comparisons, then the tree
        quantizer = sum(prim_levels(q) for q in progs[name].prims[-2:])
        assert cell_levels(progs[name]) == depth + quantizer, name


@pytest.mark.parametrize("wide", [False, True])
def test_tables_on_breakpoints_engines_equal_the_reference(wide: bool) -> None:
    same_as_the_references(curve_pipe(wide=wide), wide, CURVE_CODES)


@pytest.mark.parametrize("dsp, wide", [(0, True), (0, False), (1, False)])
def test_tables_on_breakpoints_every_target_is_bit_exact_and_fails_a_corrupted_vector(
        dsp: int, wide: bool, tmp_path: Path) -> None:
    every_target(curve_pipe(with_dsp(Params(), dsp), wide), CURVE_CODES, dsp, tmp_path,
                 bad_out=7, bad_flag=3)


# --- shared tables: two readers, one ROM ----------------------------------------------------
def shared_graph() -> Graph:
    """One curve on breakpoints read by both inputs (two motors, one friction curve) and one
    uniform table read by both: ``lut(…, table=)``."""
    b = _inputs()
    b.lut("fr", "in_a", YS, breakpoints=XS)
    b.lut("fs", "in_b", table="fr")
    b.lut("u", "in_a", [0.0, 2.0, -1.0, 5.0], -3000.0, 3000.0)
    b.lut("w", "in_b", table="u")
    b.const("k", 1000.0)
    b.op("d", Op.SUB, "fr", "fs")
    b.op("e", Op.ADD, "u", "w")
    b.output("out_a", Op.MUL, "k", "d", bits=16)
    b.output("out_b", Op.MUL, "k", "e", bits=16)
    return b.build(["out_a", "out_b"], title="shared tables")


def shared_pipe(params: Params | None = None) -> Pipeline:
    return Pipeline(Config(params=params or Params(), types={
        "default": {"wl": 24, "const_wl": 18}, "nodes": {"fr_sl": "<±30,1>"}},
        source="t.toml"), graph=shared_graph())


def test_two_readers_of_a_table_share_its_nodes_and_its_roms() -> None:
    """One TABLE node per table (the second reader adds only its index and reads), and in
    the netlist one ROM per table and kind of words, read by both cells; the engines equal
    the reference; a wrong table= is one line."""
    pipe = shared_pipe()
    g = pipe.graph
    assert [n.name for n in g if n.op is Op.TABLE] == ["fr_xs", "fr_tab", "fr_sl", "u_tab"]
    assert g["fs_v"].args == ("fs_i", "fr_tab") and g["w_d"].args == ("w_t", "u_tab")
    rs = roms(pipe.netlist)
    assert [(r.name, r.readers) for r in rs] == [
        ("rom_fr_x0", ("fr_x0", "fs_x0")), ("rom_fr_v", ("fr_v", "fs_v")),
        ("rom_fr_s", ("fr_s", "fs_s")), ("rom_u_v", ("u_v", "w_v")), ("rom_u_d", ("u_d", "w_d"))]
    c = render_target(pipe.netlist, pipe.target_options, "c")["fxpb_controller.c"].decode()
    assert c.count("static const int64_t FXPB_ROM_FR_V[") == 1
    assert c.count("FXPB_ROM_FR_V[gi_") == 2
    same_as_the_references(pipe, False, CURVE_CODES)
    b = _inputs()
    b.lut("fr", "in_a", YS, breakpoints=XS)
    with pytest.raises(GraphError, match="table='frx' is not a look-up table written before"):
        b.lut("fs", "in_b", table="frx")
    with pytest.raises(GraphError, match="give no values"):
        b.lut("fs", "in_b", YS, table="fr")


def test_shared_tables_every_target_is_bit_exact_and_fails_a_corrupted_vector(
        tmp_path: Path) -> None:
    every_target(shared_pipe(), CURVE_CODES, 0, tmp_path, bad_out=5, bad_flag=2)


def test_tables_on_breakpoints_linearize_and_report_their_roms() -> None:
    """At an operating point the segment is its constant and the table its local slope; the
    hardware report lists the three ROMs (breakpoints, values, slopes) of N − 1 words."""
    from fxp_bilateral.targets.hw_report import rom_rows

    g = curve_graph()
    consts = constant_values(g, None)
    for a, seg, slope in ((5, 2, 5.0 / 7.5), (-500, 0, 1.0 / 990.0), (31000, 3, 0.0)):
        probe: dict[str, list[float]] = {n.name: [] for n in g if n.op is not Op.TABLE}
        float_run(g, [(a, 0)], probe)
        at = {n: v[-1] for n, v in probe.items()}
        ss = controller_ss(g, consts, at=at)
        assert ("fr_i", f"segment {seg}") in ss.linearized
        gain = ss.D[ss.outputs.index("out_a"), ss.inputs.index("in_a")]
        assert gain == pytest.approx(1000.0 * slope, rel=1e-12, abs=1e-12)
    rows = {r["table"]: r for r in rom_rows(curve_pipe().netlist)}
    assert {t: r["reads"] for t, r in rows.items() if t.startswith("fr_")} == {
        "fr_xs": ["fr_x0"], "fr_tab": ["fr_v"], "fr_sl": ["fr_s"]}
    assert rows["fr_xs"]["words_per_read"] == 4


# --- a user's controller through the flow -----------------------------------------------------
F_C = 0.09  #: Coulomb friction the compensation cancels [N]


def pd_friction(p: Params, comp: str) -> Graph:
    """The bilateral PD of docs/examples/pd_controller.py with friction compensation on both
    sides: Coulomb, F_c·sign(ė) (sign of the error's difference: no select), or a measured
    Stribeck-like curve of the error's velocity on uneven breakpoints."""
    b = GraphBuilder()
    b.input("pos_m", p.sensors.adc_bits)
    b.input("pos_s", p.sensors.adc_bits)
    b.const("lsb_x", p.LSB_x)
    b.const("gain_k", 150.0)
    b.const("gain_b", 2.3 / p.controller.Ts)
    b.const("f_c", F_C)
    b.const("limit", p.plant.f_max)
    b.const("per_newton", 1.0 / p.LSB_f)
    b.op("dpos", Op.SUB, "pos_m", "pos_s")
    b.op("err", Op.MUL, "lsb_x", "dpos")
    b.delay("err_prev", "err", prime=True)
    b.op("derr", Op.SUB, "err", "err_prev")
    b.op("spring", Op.MUL, "gain_k", "err")
    b.op("damper", Op.MUL, "gain_b", "derr")
    b.op("coupling", Op.ADD, "spring", "damper")
    if comp == "sign":
        b.op("dir", Op.SIGN, "derr", doc="sign(ė)")
        b.op("fric", Op.MUL, "f_c", "dir", doc="F_c·sign(ė)")
    else:
        b.const("per_ts", 1.0 / p.controller.Ts)
        b.op("vel", Op.MUL, "per_ts", "derr", doc="ė [m/s]")
        b.lut("fric", "vel", [-F_C, -0.8 * F_C, -1.2 * F_C, 0.0, 1.2 * F_C, 0.8 * F_C, F_C],
              breakpoints=[-0.5, -0.05, -0.004, 0.0, 0.004, 0.05, 0.5], doc="F(ė), measured")
    b.op("push", Op.ADD, "coupling", "fric")
    b.op("push_m", Op.NEG, "push")
    b.op("lim_m", Op.CLAMP, "push_m", "limit")
    b.op("lim_s", Op.CLAMP, "push", "limit")
    b.output("force_m", Op.MUL, "per_newton", "lim_m", bits=p.sensors.dac_bits)
    b.output("force_s", Op.MUL, "per_newton", "lim_s", bits=p.sensors.dac_bits)
    return b.build(["force_m", "force_s"], title="PD with friction compensation")


@pytest.fixture(scope="module", params=["sign", "curve"])
def pd_fc(request: pytest.FixtureRequest) -> Pipeline:
    p = Params()
    return Pipeline(Config(params=p, types={"default": {"wl": 24, "const_wl": 18}},
                           source="t.toml"), graph=pd_friction(p, request.param))


def test_pd_with_friction_compensation_designs_and_analyzes(pd_fc: Pipeline) -> None:
    """The ranges (float and fixed closed loops) type the sign node or the segment; the
    analysis linearizes it at each scenario's operating point as its constant."""
    from fxp_bilateral.api import analyze

    d = pd_fc.design
    node = "dir" if "dir" in {n.name for n in pd_fc.graph} else "fric_i"
    assert d.fx(node).frac >= 0 and d.fx(node).wl == 24
    a = analyze(pd_fc, narrow_wl=None).to_json()
    taken = {sc["nodes"][node] for sc in a["linearized"]["scenarios"].values()}
    allowed = ({"constant -1", "constant +0", "constant +1"} if node == "dir" else
               {f"segment {i}" for i in range(6)})
    assert taken and taken <= allowed, taken


def test_pd_with_friction_compensation_at_gate_level(pd_fc: Pipeline, tmp_path: Path) -> None:
    """Yosys (xc5v) maps it; the synthesized xc7 netlist is bit-exact on the stress set."""
    from fxp_bilateral.stages.hardware import hw_report
    from fxp_bilateral.targets.gatelevel import netlist_testbench
    from fxp_bilateral.targets.verify import verify

    from .helpers import write_stress_vectors
    from .test_hardware import VERILATOR, ci_yosys

    for t in VERILATOR:
        need_tool(t)
    y = ci_yosys()
    rep = hw_report(pd_fc, y)
    assert rep.lut > 0 and rep.dsp48e >= 1
    vec = tmp_path / "vectors"
    write_stress_vectors(pd_fc, vec)
    res = verify(pd_fc, ["verilog"], vec, netlist=netlist_testbench("xc7", y.cmd[0]))
    assert res and all(r.passed and r.complete for r in res), [r.message for r in res]


def test_a_port_named_like_a_cells_temporary_is_refused(tmp_path: Path) -> None:
    """The HDL declares the cell programs' temporaries as wires ``<tag>_<cell>`` (a clamp's
    lower select: ``lw_<cell>``): an input port of that name is refused in one line, naming
    both, instead of two declarations of one signal."""
    from fxp_bilateral.errors import UserError
    from fxp_bilateral.targets.verify import write_target

    b = GraphBuilder()
    b.input("lw_y", 16)
    b.input("in_b", 16)
    b.const("lim", 100.0)
    b.op("y", Op.CLAMP, "lw_y", "lim")
    b.output("out_a", Op.ADD, "y", "in_b", bits=16)
    b.output("out_b", Op.SUB, "y", "in_b", bits=16)
    pipe = Pipeline(Config(params=Params(), types={"default": {"wl": 24, "const_wl": 18}},
                           source="t.toml"), graph=b.build(["out_a", "out_b"]))
    for name in ("verilog", "vhdl"):
        with pytest.raises(UserError, match="'lw_y' and 'lw_y' collide") as e:
            write_target(pipe, name, tmp_path / name)
        assert "\n" not in str(e.value) and not any((tmp_path / name).iterdir())
