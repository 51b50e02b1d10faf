"""Cross-target fuzzing of bit-exactness: random fixed-point designs and random input codes.

Designs of the kind a user explores: per-node word lengths 1–64, IWLs a few bits off the range
analysis, signed and unsigned nodes, every rounding and overflow mode, narrow types that
overflow and wide ones whose intermediates pass 64 bits, ADC/DAC widths across their accepted
range. For each, the compiled (or exact Python-integer) engine must equal the independent
node-by-node reference — the table interpreter and the compiled kernels (the graph kernel on
every design, the design kernel too on those through every target; a wide design's design
kernel is the compiled double-word one where its words fit int64) — and the generated
targets must reproduce the engine's DAC codes and
sticky flags on every step: C (gcc, and gcc with UBSan/ASan) on every design, and on a few of
them HLS C++ (g++ and the ap_fixed headers), Verilog (Verilator, Icarus) and VHDL (GHDL), the
HDL as the parallel datapath or on 1 or 2 shared multipliers, its products by a constant on
multipliers or as shift-adds (every ``[hardware] const_mult``), serving 1–4 axis pairs
(``[axes] n``: every axis its own input codes, time-multiplexed through the one datapath). A
design the tool refuses must be refused with one line (a UserError), never a traceback.

Bounded and seeded (hypothesis, derandomized) for CI; ``FXPB_FUZZ_EXAMPLES=N`` runs N designs
through C and N/4 through every target (a long run).
"""

from __future__ import annotations

import dataclasses
import os
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fxp_bilateral.config import Config
from fxp_bilateral.engines.reference import fixed_run
from fxp_bilateral.engines.sim import open_loop
from fxp_bilateral.errors import UserError
from fxp_bilateral.fixedpoint.design import default_rules_table, iwl_for
from fxp_bilateral.load import load_config
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, Op
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.params import CONST_MULT, Axes, Params, Sensors
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.registry import target
from fxp_bilateral.targets.vectors import VectorSet
from fxp_bilateral.targets.verify import required_tools, run_set, write_target

from .conftest import need_ap_types, need_tool

LONG = int(os.environ.get("FXPB_FUZZ_EXAMPLES", "0"))
N_C = LONG or 14  #: designs through the model and C
N_ALL = max(1, LONG // 4) if LONG else 3  #: designs through every target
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
    before = os.environ.get("FXPB_KERNEL")
    for kind in ("table", *kernels):  # wide: Python integers, or double words (design)
        os.environ["FXPB_KERNEL"] = kind
        try:
            out, oc, of, _ = open_loop(d, [codes.astype(np.int32) if fits else codes])
        finally:
            if before is None:
                del os.environ["FXPB_KERNEL"]
            else:
                os.environ["FXPB_KERNEL"] = before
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
    tools = required_tools(names, sanitize=True)
    vec = tmp / "fuzz.txt"
    vec.write_text(vs.text())
    for name in names:
        src = tmp / name
        write_target(pipe, name, src)
        for tb in target(name).testbenches(sanitize=True):
            work = tmp / f"build-{name}-{tb.name}"
            work.mkdir()
            cmd = tb.build(src, work, tools)
            r = run_set(cmd, tb, name, "fuzz", vec, vs.steps, None)
            assert r.passed, f"{name}/{tb.name} on design {pipe.design.hash}: {r.message}"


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
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    print_blob=True, suppress_health_check=[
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
OPS = ("add", "sub", "mul", "neg", "clamp", "abs", "min", "max", "select", "select", "lut")
COMPARES = ("lt", "le", "gt", "ge", "eq", "ne")


@st.composite
def random_graphs(draw: st.DrawFn) -> tuple[Graph, dict[str, Any]]:
    """A random controller written with the public builder: 2 inputs, 2–5 constants, 3–16
    operations on any earlier node or register — arithmetic, abs/min/max, selects on random
    Booleans (comparisons, and/or/not of them, registers of them) and look-up tables of
    random entries on random grids —, 0–3 registers (feedback from any operation, some
    primed), 2 outputs; every typed node given an explicit random type and modes."""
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
                bools.append(b.delay(f"{tag}r", draw(st.sampled_from(bools))))
            else:
                bools.append(b.op(f"{tag}l", kind, draw(st.sampled_from(bools)),
                                  draw(st.sampled_from(bools))))
        else:
            x, y = draw(st.sampled_from(pool + consts)), draw(st.sampled_from(pool))
            bools.append(b.op(f"{tag}c", draw(st.sampled_from(COMPARES)), x, y))
        return bools[-1]

    ops = []
    for i in range(draw(st.integers(3, 16))):
        op = draw(st.sampled_from(OPS))
        a = draw(st.sampled_from(pool + consts if op == "mul" else pool))
        name = f"n{i}"
        if op in ("neg", "abs"):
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
            hi = lo + float(draw(st.sampled_from([512 * (n - 1), draw(st.integers(1, 60000))])))
            ops.append(b.lut(name, a, values, lo, hi))
        else:
            other = draw(st.sampled_from(consts if op == "mul" and a not in consts else pool))
            if op == "mul" and a in consts and other in consts:
                other = "in_a"
            ops.append(b.op(name, op, a, other))
        pool.append(ops[-1])
    computed = list(ops)
    for r in regs:
        b.delay(r, draw(st.sampled_from(computed)))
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
        if n.io is None:
            wl, iwl = draw(st.integers(2, 48)), draw(st.integers(-6, 24))
            entry["type"] = f"<{'±' if draw(st.integers(0, 5)) else '+'}{wl},{iwl}>"
        nodes[n.name] = entry
    default = {"const_wl": draw(st.integers(8, 32))}
    return g, {"default": default, "nodes": nodes}


@fuzz_settings(LONG or 12)
@given(gt=random_graphs(), data=st.data())
def test_random_graphs_model_and_c_agree(gt: tuple[Graph, dict[str, Any]],
                                         data: st.DataObject,
                                         tmp_path_factory: pytest.TempPathFactory) -> None:
    need_tool("gcc")
    graph, types = gt
    pipe = design_or_refusal(Params(), types, graph)
    if pipe is None:
        return
    vs = model_outputs(pipe, data.draw(input_codes(16)))
    check_targets(pipe, vs, ["c"], tmp_path_factory.mktemp("fuzz-graph-c"))


@fuzz_settings(max(1, LONG // 4) if LONG else 2)
@given(gt=random_graphs(), data=st.data())
def test_random_graphs_every_target_agrees(gt: tuple[Graph, dict[str, Any]],
                                           data: st.DataObject,
                                           tmp_path_factory: pytest.TempPathFactory) -> None:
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
