"""The quantization primitives (round to fewer fraction bits by each mode, then saturate or
wrap) primitive by primitive against ``fxtype``'s quantizer, the rule's own statement, in
every language: exhaustively on small words through C, HLS C++ (ap_fixed's own modes),
Verilog (Verilator, Icarus), VHDL (GHDL) and every engine kind; on wide words (hypothesis)
through the table interpreter, on int64 and on Python integers, and a batch of wide words
through every language and engine kind at once."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from fxp_bilateral.config import Config
from fxp_bilateral.engines.kernel import use_kernel
from fxp_bilateral.engines.sim import open_loop
from fxp_bilateral.errors import UserError
from fxp_bilateral.fixedpoint.fxtype import FxType, Overflow, Round, requantize
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, Op
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.vectors import VectorSet

from .conftest import need_ap_types, need_tool
from .helpers import check_every_testbench

BITS = 10  #: the small words' inputs: every 10-bit code
#: q_sat: x·2^−3 rounded to 0 fraction bits and saturated into 6 bits; q_wrap: y·2^−2 into 6
#: bits, wrapped (the HLS top takes one DAC width) — ties, both rails and wraps at both ends
#: occur among the 1024 codes
CASES = (("q_sat", "in_a", 3, 6, Overflow.SATURATE), ("q_wrap", "in_b", 2, 6, Overflow.WRAP))


def small_graph() -> Graph:
    b = GraphBuilder()
    b.input("in_a", BITS)
    b.input("in_b", BITS)
    for name, x, shift, bits, _ in CASES:
        k = b.const(f"k_{name}", 2.0**-shift)
        b.output(name, Op.MUL, k, x, bits=bits)
    return b.build([c[0] for c in CASES], title="the quantization primitives")


def small_pipe(rnd: Round) -> Pipeline:
    types = {"default": {"wl": 24, "const_wl": 8},
             "nodes": {name: {"round": rnd.value, "overflow": ovf.value}
                       for name, _, _, _, ovf in CASES}}
    return Pipeline(Config(params=Params(), types=types, source="t.toml"), graph=small_graph())


#: every code of in_a, and of in_b in the other order
CODES = np.stack([np.arange(-(1 << (BITS - 1)), 1 << (BITS - 1)),
                  np.arange((1 << (BITS - 1)) - 1, -(1 << (BITS - 1)) - 1, -1)], axis=1)


def oracle(rnd: Round) -> VectorSet:
    """The expected codes and flags from fxtype.requantize alone (the value x·2^−shift is
    exact: no engine, netlist or target involved)."""
    dac = np.zeros((len(CODES), len(CASES)), dtype=np.int64)
    first = np.full(len(CASES), -1, dtype=np.int64)
    counts = np.zeros(len(CASES), dtype=np.int64)
    for j, (_, x, shift, bits, ovf) in enumerate(CASES):
        col = 0 if x == "in_a" else 1
        t = FxType(True, bits, bits)
        for k, code in enumerate(CODES[:, col]):
            raw, over = requantize(int(code), shift, t, rnd, ovf)
            dac[k, j] = raw
            if over:
                counts[j] += 1
                if first[j] < 0:
                    first[j] = k
    return VectorSet("primitives", "stress", CODES, dac.astype(np.int32), first, counts)


def test_the_oracle_covers_every_side() -> None:
    """Among the codes: ties broken each way, saturation at both rails, wraps at both ends."""
    for rnd in Round:
        vs = oracle(rnd)
        q_sat, q_wrap = vs.dac[:, 0], vs.dac[:, 1]
        assert q_sat.min() == -32 and q_sat.max() == 31
        assert q_wrap.min() == -32 and q_wrap.max() == 31 and vs.overflow_counts[1] > 0
        y = CODES[:, 1]
        assert (q_wrap[y > 200] < 0).any() and (q_wrap[y < -200] > 0).any()  # both ends
    ties = CODES[:, 0] % 8 == 4  # x/8 = n + 1/2
    up, even = oracle(Round.HALF_UP).dac[ties, 0], oracle(Round.HALF_EVEN).dac[ties, 0]
    assert (up != even).any() and (up == even).any()


@pytest.mark.parametrize("rnd", list(Round))
def test_every_engine_kind_equals_the_quantizer(rnd: Round) -> None:
    pipe = small_pipe(rnd)
    vs = oracle(rnd)
    q = [n.name for n in pipe.graph.quantized]
    assert q == [c[0] for c in CASES]
    for kind in ("table", "graph", "design"):
        with use_kernel(kind):
            out, oc, of, _ = open_loop(pipe.design, [CODES.astype(np.int32)])
        assert np.array_equal(out[0], vs.dac), kind
        assert of[0].tolist() == vs.first_overflow.tolist(), kind
        assert oc[0].tolist() == vs.overflow_counts.tolist(), kind


@pytest.mark.parametrize("rnd", list(Round))
def test_every_language_equals_the_quantizer(rnd: Round, tmp_path: Path) -> None:
    """C, HLS C++, Verilog and VHDL on the quantizer's own codes and flags, every step (and
    each testbench failing on one of them corrupted)."""
    for t in ("gcc", "g++", "verilator", "iverilog", "vvp", "ghdl", "make"):
        need_tool(t)
    need_ap_types()
    check_every_testbench(small_pipe(rnd), ["c", "hls", "verilog", "vhdl"], oracle(rnd),
                          tmp_path, bad_out=516, bad_flag=1000)


# --- wide words ------------------------------------------------------------------------------
@st.composite
def wide_cases(draw: st.DrawFn) -> dict[str, Any]:
    """A constant of 8–64 bits at any scale times a 16-bit code, into a random type of up to
    64 bits (IWL −64 … 128, one in four unsigned) by a random mode."""
    wl = draw(st.integers(2, 64))
    return {"k": draw(st.sampled_from([1, -1])) * draw(st.floats(0.5, 1.0))
            * 2.0 ** draw(st.integers(-90, 90)),
            "const_wl": draw(st.integers(8, 64)),
            "t": FxType(draw(st.integers(0, 3)) > 0, wl, draw(st.integers(-64, 128))),
            "rnd": draw(st.sampled_from(list(Round))),
            "ovf": draw(st.sampled_from(list(Overflow))),
            "codes": draw(st.lists(st.integers(-32768, 32767), min_size=1, max_size=4))}


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(case=wide_cases())
def test_wide_words_equal_the_quantizer(case: dict[str, Any]) -> None:
    """c = k·x quantized into the drawn type: the interpreter's value (int64, or Python
    integers past 62 bits) = requantize of the exact product, flag included."""
    b = GraphBuilder()
    b.input("x", 16)
    b.input("y", 16)
    b.const("k", case["k"])
    b.op("c", Op.MUL, "k", "x")
    b.const("z", 0.0)
    b.output("o1", Op.MUL, "z", "c", bits=16)
    b.output("o2", Op.ADD, "x", "y", bits=17)
    t: FxType = case["t"]
    types = {"default": {"const_wl": case["const_wl"]},
             "nodes": {"c": {"type": str(t), "round": case["rnd"].value,
                             "overflow": case["ovf"].value}}}
    pipe = Pipeline(Config(params=Params(), types=types, source="t.toml"),
                    graph=b.build(["o1", "o2"]))
    try:
        pipe.netlist  # noqa: B018
    except UserError as e:  # an exact intermediate past 128 bits: refused (documented)
        assert "bit exact intermediate" in str(e)
        assume(False)
    d = pipe.design
    k_raw, k_frac = d.const_raw["k"], d.fx("k").frac
    names = [n.name for n in pipe.graph]
    for x in case["codes"]:
        want, over = requantize(k_raw * x, k_frac, t, case["rnd"], case["ovf"])
        codes = np.array([[x, 0]], dtype=np.int32 if pipe.netlist.fits_int64 else np.int64)
        with use_kernel("table"):
            _, _, of, rng = open_loop(d, [codes], track_ranges=True)
        assert rng is not None
        got = rng[0, names.index("c")]
        assert int(got[0]) == int(got[1]) == want, (x, str(t))
        assert (of[0, [n.name for n in pipe.graph.quantized].index("c")] == 0) == over


# --- wide words in every language ---------------------------------------------------------------
#: the wide cells of the batch (each observed through two 32-bit outputs: 2 x CASES_WIDE codes)
CASES_WIDE = 24


def wide_batch_graph(cases: list[dict[str, Any]]) -> Graph:
    """Per case i: c_i = k_i·x quantized into the drawn type (the primitive under test),
    then its raw integer r observed exactly: lo_i = r wrapped into 32 bits (c_i·2^F, F its
    fraction bits, truncated: exact) and hi_i = ⌊r / 2^32⌋ (c_i·2^(F − 32), truncated)."""
    b = GraphBuilder()
    b.input("x", 16)
    b.input("y", 16)
    outs = []
    for i, case in enumerate(cases):
        t: FxType = case["t"]
        b.const(f"k{i}", case["k"])
        b.op(f"c{i}", Op.MUL, f"k{i}", "x")
        b.const(f"s{i}", 2.0 ** t.frac)
        b.const(f"h{i}", 2.0 ** (t.frac - 32))
        outs += [b.output(f"lo{i}", Op.MUL, f"s{i}", f"c{i}", bits=32),
                 b.output(f"hi{i}", Op.MUL, f"h{i}", f"c{i}", bits=32)]
    b.op("unused", Op.ADD, "x", "y")  # the second input read (the teleoperator's two codes)
    outs.append(b.output("o_y", Op.ADD, "unused", "x", bits=32))
    return b.build(outs, title="wide quantization primitives")


def wide_batch_pipe(cases: list[dict[str, Any]]) -> Pipeline:
    nodes: dict[str, Any] = {}
    for i, case in enumerate(cases):
        t: FxType = case["t"]
        nodes[f"k{i}"] = {"wl": case["const_wl"]}
        nodes[f"c{i}"] = {"type": str(t), "round": case["rnd"].value,
                          "overflow": case["ovf"].value}
        nodes[f"lo{i}"] = {"round": "truncate", "overflow": "wrap"}
        nodes[f"hi{i}"] = {"round": "truncate", "overflow": "saturate"}
    types = {"default": {"wl": 24, "const_wl": 8}, "nodes": nodes}
    return Pipeline(Config(params=Params(), types=types, source="t.toml"),
                    graph=wide_batch_graph(cases))


def wide_batch_oracle(pipe: Pipeline, cases: list[dict[str, Any]], codes: np.ndarray
                      ) -> VectorSet:
    """Every output code and flag from fxtype.requantize alone: the product k_raw·x into the
    drawn type, its raw integer r wrapped and shifted into the two 32-bit codes."""
    d = pipe.design
    q = [n.name for n in pipe.graph.quantized]
    out_names = list(pipe.graph.outputs)
    code32 = FxType(True, 32, 32)
    dac = np.zeros((len(codes), len(out_names)), dtype=np.int64)
    first = np.full(len(q), -1, dtype=np.int64)
    counts = np.zeros(len(q), dtype=np.int64)

    def seen(name: str, k: int, over: bool) -> None:
        j = q.index(name)
        if over:
            counts[j] += 1
            if first[j] < 0:
                first[j] = k
    for k, (x, y) in enumerate(codes):
        for i, case in enumerate(cases):
            t: FxType = case["t"]
            r, over = requantize(d.const_raw[f"k{i}"] * int(x), d.fx(f"k{i}").frac, t,
                                 case["rnd"], case["ovf"])
            seen(f"c{i}", k, over)
            lo, lo_over = requantize(r, 0, code32, Round.TRUNCATE, Overflow.WRAP)
            hi, hi_over = requantize(r, 32, code32, Round.TRUNCATE, Overflow.SATURATE)
            dac[k, out_names.index(f"lo{i}")], dac[k, out_names.index(f"hi{i}")] = lo, hi
            seen(f"lo{i}", k, lo_over)
            seen(f"hi{i}", k, hi_over)
        dac[k, out_names.index("o_y")] = 2 * int(x) + int(y)
    return VectorSet("wide", "stress", codes, dac, first, counts)


def wide_batch(seed: int) -> tuple[list[dict[str, Any]], np.ndarray]:
    """CASES_WIDE cases drawn as wide_cases draws them (seeded: hypothesis picks the seed,
    so its first, simplest example is a random batch too) whose design lowers, and 40 input
    codes: the rails, 0, ±1 and random ones."""
    rng = np.random.default_rng(seed)
    cases: list[dict[str, Any]] = []
    while len(cases) < CASES_WIDE:
        t = FxType(bool(rng.integers(0, 4)), int(rng.integers(2, 65)),
                   int(rng.integers(-64, 129)))
        if not -60 <= t.frac <= 90:
            continue  # its observers 2^F, 2^(F − 32) would leave the constants' range
        case = {"k": float(rng.choice([1, -1]) * rng.uniform(0.5, 1.0)
                           * 2.0 ** int(rng.integers(-90, 91))),
                "const_wl": int(rng.integers(8, 65)), "t": t,
                "rnd": list(Round)[int(rng.integers(0, len(Round)))],
                "ovf": list(Overflow)[int(rng.integers(0, len(Overflow)))]}
        try:
            wide_batch_pipe([case]).netlist  # noqa: B018
        except UserError:
            continue  # an exact intermediate past 128 bits: refused (documented)
        cases.append(case)
    xs = np.concatenate([[-32768, 32767, 0, 1, -1], rng.integers(-32768, 32768, size=35)])
    ys = rng.integers(-32768, 32768, size=40)
    return cases, np.stack([xs, ys], axis=1).astype(np.int64)


@settings(max_examples=1, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck), phases=(Phase.generate,))
@given(seed=st.integers(0, 2**32 - 1))
def test_wide_words_equal_the_quantizer_in_every_language(
        seed: int, tmp_path_factory: pytest.TempPathFactory) -> None:
    """A batch of wide cells (up to 64 bits, IWL −64 … 128, every mode, one in four
    unsigned) through every engine kind, C, HLS C++, Verilog and VHDL: each cell's raw value
    (two 32-bit codes) and its flag as fxtype.requantize gives them, every step; each
    testbench fails the set with one code or one flag corrupted."""
    cases, codes = wide_batch(seed)
    pipe = wide_batch_pipe(cases)
    vs = wide_batch_oracle(pipe, cases, codes)
    assert {c["t"].wl > 32 for c in cases} == {True, False}
    assert vs.overflow_counts.any() and not vs.overflow_counts.all()
    run = codes.astype(np.int32) if pipe.netlist.fits_int64 else codes
    for kind in ("table", "graph", "design"):
        with use_kernel(kind):
            out, oc, of, _ = open_loop(pipe.design, [run])
        assert np.array_equal(out[0], vs.dac), kind
        assert of[0].tolist() == vs.first_overflow.tolist(), kind
        assert oc[0].tolist() == vs.overflow_counts.tolist(), kind
    for t in ("gcc", "g++", "verilator", "iverilog", "vvp", "ghdl", "make"):
        need_tool(t)
    need_ap_types()
    check_every_testbench(pipe, ["c", "hls", "verilog", "vhdl"], vs,
                          tmp_path_factory.mktemp("wide"), bad_out=7, bad_flag=3)
