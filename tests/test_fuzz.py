"""Cross-target fuzzing of bit-exactness: random fixed-point designs, random controller graphs
and random input codes.

Designs of the kind a user explores: per-node word lengths 1–64, IWLs a few bits off the range
analysis, signed and unsigned nodes, every rounding and overflow mode, narrow types that
overflow and wide ones whose intermediates pass 64 bits, ADC/DAC widths across their accepted
range. Graphs of every op written with the public builder (:func:`random_graphs`): squares and
products of data nodes, constants at the ends of the range, types with IWL below 0 or more
than 32 above the word length, unsigned words, primed registers read and unread, a primed
register closing a loop (refused). For each, the engines must equal the independent
node-by-node reference — the table interpreter and the compiled kernels (every random graph
on the graph and the design kernel; the default controller's designs on the graph kernel,
and the design kernel too on those through every target; a wide design's design kernel is
the compiled double-word one where its words fit int64) — and the generated targets must
reproduce the engine's DAC codes and sticky flags on every step: C (gcc, and gcc with
UBSan/ASan) on every design and graph, and on every graph and a few designs HLS C++ (g++ and
the ap_fixed headers), Verilog (Verilator, Icarus) and VHDL (GHDL), the HDL as the parallel
datapath or on 1 or 2 shared multipliers, its products by a constant on multipliers or as
shift-adds (every ``[hardware] const_mult``), serving 1–4 axis pairs (``[axes] n``: every
axis its own input codes, time-multiplexed through the one datapath). A design the tool
refuses must be refused with one line (a UserError), never a traceback.

Bounded and seeded (hypothesis, derandomized, no shrinking: a failure names the pickle of its
case) for CI; ``FXPB_FUZZ_EXAMPLES=N`` runs N designs through C, N/4 through every target and
N graphs through everything (a long run).
"""

from __future__ import annotations

import copy
import dataclasses
import os
import pickle
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from fxp_bilateral.config import Config
from fxp_bilateral.engines.kernel import use_kernel
from fxp_bilateral.engines.reference import fixed_run
from fxp_bilateral.engines.sim import open_loop
from fxp_bilateral.errors import ToolFailure, UserError
from fxp_bilateral.fixedpoint.design import iwl_for
from fxp_bilateral.fixedpoint.tables import default_rules_table
from fxp_bilateral.load import load_config
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, GraphError, Op
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.params import CONST_MULT, Axes, Params, Sensors
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.registry import target
from fxp_bilateral.targets.vectors import VectorSet
from fxp_bilateral.targets.verify import required_tools, run_set, write_target

from .conftest import need_ap_types, need_tool

LONG = int(os.environ.get("FXPB_FUZZ_EXAMPLES", "0"))
N_C = LONG or 14  #: designs through the model and C
N_ALL = max(1, LONG // 4) if LONG else 2  #: designs through every target
STEPS = 300
ROUNDS = ("truncate", "half-up", "half-even")
OVERFLOWS = ("saturate", "wrap")
BITS = (16, 16, 16, 2, 8, 12, 24, 32)


#: word lengths, the ends of the range weighted up (1–3 bits and 60–64 bits: the corners)
WORD_LENGTHS = st.one_of(st.integers(1, 3), st.integers(60, 64), st.integers(1, 64),
                         st.integers(1, 64))


@cache
def base_ranges(adc_bits: int, dac_bits: int) -> tuple[Params, dict[str, tuple[float, float]]]:
    """Parameters with these I/O widths and their float ranges (for IWLs near the analysis)."""
    p = dataclasses.replace(load_config(None).params,
                            sensors=Sensors(adc_bits=adc_bits, dac_bits=dac_bits))
    pipe = Pipeline(Config(params=p, types=default_rules_table(), source="fuzz"))
    return p, pipe.float_ranges


@st.composite
def designs(draw: st.DrawFn) -> tuple[Params, dict[str, Any]]:
    adc, dac = draw(st.sampled_from(BITS)), draw(st.sampled_from(BITS))
    params, ranges = base_ranges(adc, dac)
    graph = Pipeline(Config(params=params, types=default_rules_table())).graph
    default = {"wl": draw(st.integers(6, 40)), "const_wl": draw(st.integers(6, 40)),
               "round": draw(st.sampled_from(ROUNDS)),
               "overflow": draw(st.sampled_from(OVERFLOWS)),
               "margin_bits": draw(st.integers(0, 2))}
    nodes: dict[str, Any] = {}
    for n in graph:
        if n.op in (Op.INPUT, Op.DELAY):
            continue
        if n.op is Op.CONST:
            if draw(st.integers(0, 3)) == 0:
                nodes[n.name] = {"wl": draw(st.integers(4, 64))}
            continue
        entry: dict[str, Any] = {}
        if n.io is None and draw(st.integers(0, 2)) == 0:
            wl = draw(WORD_LENGTHS)
            lo, hi = ranges[n.name]
            signed = draw(st.integers(0, 4)) > 0
            iwl = iwl_for(max(abs(lo), abs(hi)), signed) + draw(st.integers(-3, 3))
            entry["type"] = f"<{'±' if signed else '+'}{wl},{max(-64, min(128, iwl))}>"
        if draw(st.booleans()):
            entry["round"] = draw(st.sampled_from(ROUNDS))
        if draw(st.booleans()):
            entry["overflow"] = draw(st.sampled_from(OVERFLOWS))
        if entry:
            nodes[n.name] = entry
    return params, {"default": default, "nodes": nodes}


@st.composite
def input_codes(draw: st.DrawFn, bits: int) -> np.ndarray:
    """Random walks, uniform codes, the rails and jumps between them (seeded by hypothesis)."""
    lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    parts = [np.cumsum(rng.integers(-3, 4, size=(60, 2)), axis=0),
             rng.integers(lo, hi, size=(60, 2), endpoint=True),
             np.tile([[hi, lo]], (30, 1)), np.tile([[lo, hi]], (30, 1)),
             np.tile([[hi, hi], [lo, lo]], (30, 1)), np.zeros((STEPS - 240, 2), dtype=np.int64)]
    return np.clip(np.concatenate(parts), lo, hi).astype(np.int64)


def model_outputs(pipe: Pipeline, codes: np.ndarray, kernels: tuple[str, ...] = ("graph",)
                  ) -> VectorSet:
    """The engine's DAC codes and flags, held against the independent reference — the table
    interpreter and the compiled ``kernels`` (engines/kernel.py) alike."""
    d = pipe.design
    fits = lower(d).fits_int64
    ref, st_ = fixed_run(d, [(int(a), int(b)) for a, b in codes])
    for kind in ("table", *kernels):  # wide: Python integers, or double words (design)
        with use_kernel(kind):
            out, oc, of, _ = open_loop(d, [codes.astype(np.int32) if fits else codes])
        assert np.array_equal(out[0], np.array(ref)), f"engine ({kind}) differs from the reference"
        first = {n.name: k for n, k in zip(d.graph.quantized, of[0], strict=True) if k >= 0}
        assert first == st_.overflow_first, f"engine's ({kind}) overflow steps differ"
    return VectorSet("fuzz", "stress", codes, out[0], of[0], oc[0])


def axes_outputs(pipe: Pipeline, codes: list[np.ndarray], kernels: tuple[str, ...] = ("graph",)
                 ) -> VectorSet:
    """:func:`model_outputs` of every axis (axis k fed ``codes[k]``), as one vector set of
    the device's axes."""
    per = [model_outputs(pipe, c, kernels) for c in codes]
    return dataclasses.replace(per[0], axes=tuple(per[1:]))


def with_axes(params: Params, n: int) -> Params:
    """The device as ``n`` independent axis pairs (``[axes] n``)."""
    return dataclasses.replace(params, axes=Axes(n=n))


def design_or_refusal(params: Params, types: dict[str, Any], graph: Graph | None = None
                      ) -> Pipeline | None:
    """The pipeline of the design (of ``graph``, else the config's controller), or None when
    the tool refuses it — with one line."""
    pipe = Pipeline(Config(params=params, types=types, source="fuzz.toml"), graph=graph)
    try:
        pipe.netlist  # noqa: B018  (resolve, validate, lower)
    except UserError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "Traceback" not in msg
        return None
    return pipe


def check_targets(pipe: Pipeline, vs: VectorSet, names: list[str], tmp: Path) -> None:
    """Every testbench of every target in ``names`` passes ``vs`` (a failure names the
    design and the pickle of the case it leaves in ``tmp``: its graph, types, parameters and
    vectors)."""
    tools = required_tools(names, sanitize=True)
    vec = tmp / "fuzz.txt"
    vec.write_text(vs.text())
    case = tmp / "case.pkl"
    case.write_bytes(pickle.dumps((pipe.graph, pipe.cfg.types, pipe.cfg.params, vs)))
    for name in names:
        src = tmp / name
        write_target(pipe, name, src)
        for tb in target(name).testbenches(sanitize=True):
            work = tmp / f"build-{name}-{tb.name}"
            work.mkdir()
            where = f"{name}/{tb.name} on design {pipe.design.hash} (case: {case})"
            try:
                cmd = tb.build(src, work, tools)
            except ToolFailure as e:
                raise AssertionError(f"{where}: {e}") from None
            r = run_set(cmd, tb, name, "fuzz", vec, vs.steps, None)
            assert r.passed, f"{where}: {r.message}"


def need_every_tool() -> None:
    for t in ("gcc", "g++", "verilator", "iverilog", "vvp", "ghdl"):
        need_tool(t)
    need_ap_types()


def with_dsp(params: Params, dsp: int, const_mult: str = "dsp") -> Params:
    """The HDL as the fully parallel datapath (0) or on ``dsp`` shared multiplier units, its
    products by a constant on multipliers or as shift-adds (``const_mult``)."""
    return dataclasses.replace(params, hardware=dataclasses.replace(
        params.hardware, dsp=dsp, const_mult=const_mult))


def fuzz_settings(n: int) -> settings:
    """n seeded examples; a failure is reported as drawn, without shrinking (an example
    runs every kernel and every tool: shrinking one took more than five minutes)."""
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    print_blob=True, phases=(Phase.explicit, Phase.generate),
                    suppress_health_check=[
                        HealthCheck.too_slow, HealthCheck.data_too_large,
                        HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])


@fuzz_settings(N_C)
@given(d=designs(), data=st.data())
def test_random_designs_model_and_c_agree(d: tuple[Params, dict[str, Any]], data: st.DataObject,
                                          tmp_path_factory: pytest.TempPathFactory) -> None:
    need_tool("gcc")
    params, types = d
    n = data.draw(st.integers(1, 4))
    params = with_axes(params, n)
    pipe = design_or_refusal(params, types)
    if pipe is None:
        return
    vs = axes_outputs(pipe, [data.draw(input_codes(params.sensors.adc_bits))
                             for _ in range(n)])
    check_targets(pipe, vs, ["c"], tmp_path_factory.mktemp("fuzz-c"))


@fuzz_settings(N_ALL)
@given(d=designs(), data=st.data())
def test_random_designs_every_target_agrees(d: tuple[Params, dict[str, Any]],
                                            data: st.DataObject,
                                            tmp_path_factory: pytest.TempPathFactory) -> None:
    need_every_tool()
    params, types = d
    params = with_dsp(params, data.draw(st.sampled_from([0, 1, 2])),
                      data.draw(st.sampled_from(CONST_MULT)))
    n = data.draw(st.integers(1, 4))  # axis pairs time-multiplexed through the datapath
    params = with_axes(params, n)
    pipe = design_or_refusal(params, types)
    if pipe is None:
        return
    vs = axes_outputs(pipe, [data.draw(input_codes(params.sensors.adc_bits))
                             for _ in range(n)], ("graph", "design"))
    check_targets(pipe, vs, ["c", "hls", "verilog", "vhdl"], tmp_path_factory.mktemp("fuzz"))


# --------------------------------------------------------------------------------------------
# Random controller graphs: the engines, the netlist and every target serve any graph
# --------------------------------------------------------------------------------------------
OPS = ("add", "sub", "mul", "mul", "neg", "clamp", "abs", "sign", "min", "max", "select",
       "select", "lut")
COMPARES = ("lt", "le", "gt", "ge", "eq", "ne")
#: constants at the documented ends of the range and past 64 bits (what found the defects of
#: tests/test_fuzz_found.py): used in products (and the big ones in comparisons)
TINY = (2.0**-100, 2.0**-90, 3.0 * 2.0**-80)
BIG = (2.0**100, 1e21, 2.0**60, 7.0 * 2.0**70)


@st.composite
def random_types(draw: st.DrawFn) -> str:
    """A random type, one in six unsigned: mostly 2–48 bits with IWL −6…24; one in four
    extreme — up to 64 bits, IWL below 0 or more than 32 above the word length."""
    if draw(st.integers(0, 3)):
        wl, iwl = draw(st.integers(2, 48)), draw(st.integers(-6, 24))
    else:
        wl = draw(st.integers(2, 64))
        iwl = draw(st.one_of(st.integers(-64, -1), st.integers(wl + 33, wl + 64)))
    return f"<{'±' if draw(st.integers(0, 5)) else '+'}{wl},{max(-64, min(128, iwl))}>"


@st.composite
def random_graphs(draw: st.DrawFn) -> tuple[Graph, dict[str, Any]]:
    """A random controller written with the public builder: 2 inputs, 2–5 constants (one at an
    end of the range: 2^±100, 1e21, 2^60 …), 3–16 operations on any earlier node or register —
    arithmetic (squares and products of two data nodes among them), abs/sign/min/max, selects on
    random Booleans (comparisons, and/or/not of them, registers of them) and look-up tables of
    random entries on random grids and uneven breakpoints —, 0–3 registers (feedback from any
    operation), a primed register nothing reads and, half the time, a primed register read by an
    operation, 2 outputs; every typed node given an explicit random type and modes
    (:func:`random_types`). A primed register closing a loop is refused by the builder in one
    line naming it (drawn on a copy of the builder, then left out)."""
    b = GraphBuilder()
    b.input("in_a", 16)
    b.input("in_b", 16)
    pool = ["in_a", "in_b"]
    consts, positive = [], []
    for i in range(draw(st.integers(2, 5))):
        mag = 2.0 ** draw(st.integers(-12, 10))
        v = draw(st.sampled_from([1, -1])) * mag * draw(st.floats(0.5, 1.0))
        consts.append(b.const(f"k{i}", v))
        if v > 0:
            positive.append(consts[-1])
    tiny = b.const("kt", draw(st.sampled_from([1, -1])) * draw(st.sampled_from(TINY)))
    big = b.const("kb", draw(st.sampled_from([1, -1])) * draw(st.sampled_from(BIG)))
    regs = [f"r{i}" for i in range(draw(st.integers(0, 3)))]
    pool += regs
    bools: list[str] = []

    def boolean(tag: str) -> str:
        """A random Boolean: a new comparison, or and/or/not of earlier ones."""
        if bools and draw(st.booleans()):
            kind = draw(st.sampled_from(("and", "or", "not", "reg")))
            if kind == "not":
                bools.append(b.op(f"{tag}n", Op.NOT, draw(st.sampled_from(bools))))
            elif kind == "reg":
                # a register of a computed Boolean (a register of a register is refused)
                src = draw(st.sampled_from([x for x in bools if not x.endswith("r")]))
                bools.append(b.delay(f"{tag}r", src))
            else:
                bools.append(b.op(f"{tag}l", kind, draw(st.sampled_from(bools)),
                                  draw(st.sampled_from(bools))))
        else:
            x, y = draw(st.sampled_from(pool + consts)), draw(st.sampled_from(pool))
            if draw(st.integers(0, 3)) == 0:  # a constant past 64 bits against an input
                x, y = big, draw(st.sampled_from(["in_a", "in_b"]))
            bools.append(b.op(f"{tag}c", draw(st.sampled_from(COMPARES)), x, y))
        return bools[-1]

    ops = []
    for i in range(draw(st.integers(3, 16))):
        op = draw(st.sampled_from(OPS))
        a = draw(st.sampled_from(pool + consts if op == "mul" else pool))
        name = f"n{i}"
        if op in ("neg", "abs", "sign"):
            ops.append(b.op(name, op, a))
        elif op == "clamp":
            if not positive:
                continue
            ops.append(b.op(name, op, a, draw(st.sampled_from(positive))))
        elif op == "select":
            cond = boolean(f"b{i}")
            ops.append(b.op(name, op, cond, a, draw(st.sampled_from(pool + consts))))
        elif op == "lut":
            n = draw(st.integers(2, 6))
            values = [draw(st.integers(-64, 64)) / 16.0 for _ in range(n)]
            lo = float(draw(st.integers(-40000, 30000)))
            if draw(st.booleans()):  # on uneven breakpoints (a measured curve)
                steps = [draw(st.integers(1, 20000)) / draw(st.sampled_from([1, 4, 1000]))
                         for _ in range(n - 1)]
                xs = [lo + sum(steps[:k]) for k in range(n)]
                ops.append(b.lut(name, a, values, breakpoints=xs))
                pool.append(ops[-1])
                continue
            hi = lo + float(draw(st.sampled_from([512 * (n - 1), draw(st.integers(1, 60000))])))
            ops.append(b.lut(name, a, values, lo, hi))
        elif op == "mul" and a in consts:
            ops.append(b.op(name, op, a, draw(st.sampled_from(pool))))
        elif op == "mul":  # a square, a product of two data nodes, or by a constant
            other = draw(st.sampled_from([a, a, *pool, *consts]))
            ops.append(b.op(name, op, a, other))
        else:  # add, sub, min, max: an operand twice too
            ops.append(b.op(name, op, a, draw(st.sampled_from([a, *pool]))))
        pool.append(ops[-1])
    sq = draw(st.sampled_from(pool))
    ops.append(b.op("nsq", Op.MUL, sq, sq))  # a square in every graph
    # both ends of the constant range: an input times 2^-100 or so, times 2^100 or so
    b.op("nt", Op.MUL, tiny, draw(st.sampled_from(["in_a", "in_b"])))
    ops.append(b.op("ntb", Op.MUL, "nt", big))
    computed = list(ops)
    for r in regs:
        b.delay(r, draw(st.sampled_from(computed)))
    b.delay("rq", draw(st.sampled_from(computed)), prime=True)  # a primed register unread
    if regs:  # a primed register closing a loop: refused, naming it (on a copy)
        loop = copy.deepcopy(b)
        loop.delay("rl", "nl", prime=True)
        loop.op("nl", Op.ADD, "rl", draw(st.sampled_from(computed)))
        loop.output("out0", Op.MUL, consts[0], "nl", bits=16)
        loop.output("out1", Op.MUL, consts[0], "nl", bits=16)
        with pytest.raises(GraphError) as e:
            loop.build(["out0", "out1"])
        assert "primed register rl closes the loop" in str(e.value)
        assert "\n" not in str(e.value)
    if draw(st.booleans()):
        b.delay("rp", draw(st.sampled_from(computed[: max(1, len(computed) // 2)])),
                prime=True)
        b.op("np", Op.SUB, computed[-1], "rp")
        computed.append("np")
    for j in range(2):
        b.output(f"out{j}", Op.MUL, consts[j % len(consts)], draw(st.sampled_from(computed)),
                 bits=16)
    g = b.build(["out0", "out1"], title="fuzzed controller")
    nodes: dict[str, Any] = {}
    for n in g:
        if n.op in (Op.INPUT, Op.DELAY, Op.CONST, Op.TABLE) or g.is_boolean(n.name):
            continue
        entry: dict[str, Any] = {"round": draw(st.sampled_from(ROUNDS)),
                                 "overflow": draw(st.sampled_from(OVERFLOWS))}
        if n.name == "nt":  # 2^-100 · 2^15: where those values live
            entry["type"] = f"<±{draw(st.integers(20, 48))},-64>"
        elif n.io is None:
            entry["type"] = draw(random_types())
        nodes[n.name] = entry
    default = {"const_wl": draw(st.integers(8, 32))}
    return g, {"default": default, "nodes": nodes}


@fuzz_settings(LONG or 7)
@given(gt=random_graphs(), data=st.data())
def test_random_graphs_every_kernel_and_every_target_agree(
        gt: tuple[Graph, dict[str, Any]], data: st.DataObject,
        tmp_path_factory: pytest.TempPathFactory) -> None:
    """Every random graph on every kernel kind (table, graph, design) against the reference,
    then through every target — C (gcc and the sanitizers), HLS C++, Verilog (Verilator,
    Icarus), VHDL (GHDL) — as the parallel or a shared datapath, its constant products on
    multipliers or as shift-adds, serving 1–4 axis pairs."""
    need_every_tool()
    graph, types = gt
    params = with_dsp(Params(), data.draw(st.sampled_from([0, 1, 2])),
                      data.draw(st.sampled_from(CONST_MULT)))
    n = data.draw(st.integers(1, 4))
    params = with_axes(params, n)
    pipe = design_or_refusal(params, types, graph)
    if pipe is None:
        return
    vs = axes_outputs(pipe, [data.draw(input_codes(16)) for _ in range(n)],
                      ("graph", "design"))
    check_targets(pipe, vs, ["c", "hls", "verilog", "vhdl"],
                  tmp_path_factory.mktemp("fuzz-graph"))
