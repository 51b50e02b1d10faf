"""The quantization primitives (round to fewer fraction bits by each mode, then saturate or
wrap) primitive by primitive against ``fxtype``'s quantizer, the rule's own statement, in
every language: exhaustively on small words through C, HLS C++ (ap_fixed's own modes),
Verilog (Verilator, Icarus), VHDL (GHDL) and every engine kind; on wide words (hypothesis)
through the table interpreter, on int64 and on Python integers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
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
