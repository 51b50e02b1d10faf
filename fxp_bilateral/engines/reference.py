"""A plain, node-by-node reference evaluator of the graph (slow; for tests and checks).

Independent of the compiled engines: it walks :class:`~fxp_bilateral.model.graph.Graph`
directly and quantizes with :func:`fxp_bilateral.fixedpoint.fxtype.requantize` (Python
integers), or evaluates in float64 with the float reference's DAC rounding. The compiled
engines must match it bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..fixedpoint.design import Design
from ..fixedpoint.fxtype import FxType, Overflow, Round, requantize
from ..model.graph import COMPARE, SOURCES, Graph, Node, Op


@dataclass
class ReferenceState:
    values: dict[str, int | float] = field(default_factory=dict)
    overflow_counts: dict[str, int] = field(default_factory=dict)
    overflow_first: dict[str, int] = field(default_factory=dict)
    k: int = 0


def _exact(op: Op, fa: int, fb: int, a: int, b: int) -> tuple[int, int]:
    """Exact integer result and its fraction bits (graph.py width rules)."""
    if op is Op.MUL:
        return a * b, fa + fb
    if op is Op.NEG:
        return -a, fa
    if op is Op.ABS:
        return abs(a), fa
    if op is Op.SIGN:
        return (a > 0) - (a < 0), 0
    F = max(fa, fb)
    A, B = a << (F - fa), b << (F - fb)
    if op is Op.ADD:
        return A + B, F
    if op is Op.SUB:
        return A - B, F
    if op is Op.MIN:
        return min(A, B), F
    if op is Op.MAX:
        return max(A, B), F
    if op in COMPARE:
        return int(_COMPARE[op](A, B)), 0
    assert op is Op.CLAMP
    return min(max(A, -B), B), F


_COMPARE: dict[Op, Callable[[Any, Any], bool]] = {
    Op.LT: lambda x, y: x < y, Op.LE: lambda x, y: x <= y, Op.GT: lambda x, y: x > y,
    Op.GE: lambda x, y: x >= y, Op.EQ: lambda x, y: x == y, Op.NE: lambda x, y: x != y}


def _grid(t: int, ft: int, n: int) -> tuple[int, int, int]:
    """A table read's grid point, fraction and its fraction bits for index t (raw, ft
    fraction bits): clamp to 0 … N − 1, i = min(floor, N − 2), f = the rest."""
    F = max(ft, 0)
    T = t << max(0, -ft)
    T = min(max(T, 0), (n - 1) << F)
    i = min(T >> F, n - 2)
    return i, T - (i << F), F


@dataclass(frozen=True)
class _Step:
    """One operation node as :func:`fixed_run` evaluates it: its operands' fraction bits and
    its type, looked up once per run (not once per step)."""

    node: Node
    fracs: tuple[int, ...]  #: the operands' fraction bits (a table read: the index's)
    fx: FxType | None  #: the node's type (None: a Boolean)
    rnd: Round | None
    ovf: Overflow | None
    raws: tuple[int, ...] = ()  #: a table read's entries
    tab_frac: int = 0  #: and their fraction bits


def _steps(design: Design) -> list[_Step]:
    g = design.graph
    out = []
    for n in g:
        if n.op in SOURCES:
            continue
        if n.op in (Op.TVAL, Op.TDELTA, Op.TFRAC):
            ix, tab = n.args
            extra: dict[str, Any] = {"raws": tuple(design.table_raw[tab]),
                                     "tab_frac": design.fx(tab).frac}
            fracs: tuple[int, ...] = (design.fx(ix).frac,)
        elif n.op is Op.SEG:  # the index's and the breakpoints' fraction bits
            extra = {"raws": tuple(design.table_raw[n.args[1]])}
            fracs = tuple(design.fx(a).frac for a in n.args)
        else:
            extra = {}
            fracs = tuple(0 if g.is_boolean(a) else design.fx(a).frac for a in n.args)
        if g.is_boolean(n.name):
            out.append(_Step(n, fracs, None, None, None, **extra))
        else:
            nt = design.type_of(n.name)
            out.append(_Step(n, fracs, nt.fx, nt.rnd, nt.ovf, **extra))
    return out


def _fixed_node(s: _Step, v: dict[str, int | float]) -> tuple[int, bool]:
    """One operation node on the values so far: (its raw value, whether it overflowed)."""
    n = s.node
    if n.op in (Op.AND, Op.OR):
        p, q = int(v[n.args[0]]), int(v[n.args[1]])
        return int(bool(p and q) if n.op is Op.AND else bool(p or q)), False
    if n.op is Op.NOT:
        return 1 - int(v[n.args[0]]), False
    if n.op is Op.SELECT:
        cond, x, y = n.args
        _, fx_, fy = s.fracs
        F = max(fx_, fy)
        t = int(v[x]) << (F - fx_) if int(v[cond]) else int(v[y]) << (F - fy)
    elif n.op is Op.SEG:  # the last breakpoint (after the first) at or below t, else 0
        ft, fx = s.fracs
        F = max(ft, fx)
        T = int(v[n.args[0]]) << (F - ft)
        t = max((j for j in range(1, len(s.raws) - 1) if T >= s.raws[j] << (F - fx)),
                default=0)
        F = 0
    elif n.op in (Op.TVAL, Op.TDELTA, Op.TFRAC):
        i, f, F = _grid(int(v[n.args[0]]), s.fracs[0], len(s.raws))
        if n.op is Op.TFRAC:
            t = f
        else:
            F = s.tab_frac
            t = s.raws[i] if n.op is Op.TVAL else s.raws[i + 1] - s.raws[i]
    else:
        fa, a = s.fracs[0], int(v[n.args[0]])
        if len(n.args) > 1:
            fb, b = s.fracs[1], int(v[n.args[1]])
        else:
            fb, b = 0, 0
        t, F = _exact(n.op, fa, fb, a, b)
        if n.op in COMPARE:
            return t, False
    assert s.fx is not None and s.rnd is not None and s.ovf is not None
    return requantize(t, F, s.fx, s.rnd, s.ovf)


def fixed_run(design: Design, codes: Sequence[tuple[int, int]],
              probe: dict[str, list[int]] | None = None) -> tuple[
        list[tuple[int, int]], ReferenceState]:
    """Evaluate the bit-accurate controller on ADC codes; DAC codes per step and state.

    ``probe`` maps node names to lists that receive the node's raw value at every step."""
    g = design.graph
    st = ReferenceState()
    for n in g.consts:
        st.values[n.name] = design.const_raw[n.name]
    for n in g.delays:
        st.values[n.name] = 0
    steps = _steps(design)
    inputs = [n.name for n in g.inputs]
    primed = [(n.name, n.args[0]) for n in g.delays if n.prime]
    by_name = {s.node.name: s for s in steps}
    order = [(n.name, by_name.get(n.name)) for n in g if n.op is Op.INPUT or n.name in by_name
             or (n.op is Op.DELAY and n.prime)]
    out: list[tuple[int, int]] = []
    v = st.values
    for k, code in enumerate(codes):
        ins = dict(zip(inputs, code, strict=True))
        for name, s in order:
            if s is not None:
                r, ovf = _fixed_node(s, v)
                if ovf:
                    st.overflow_counts[name] = st.overflow_counts.get(name, 0) + 1
                    st.overflow_first.setdefault(name, k)
                v[name] = r
            elif name in ins:
                v[name] = int(ins[name])
            elif k == 0:  # a primed register: its source's value on the first step
                v[name] = v[dict(primed)[name]]
        out.append((int(v[g.outputs[0]]), int(v[g.outputs[1]])))
        if probe is not None:
            for name, lst in probe.items():
                lst.append(int(v[name]))
        for d in g.delays:
            v[d.name] = v[d.args[0]]
        st.k = k + 1
    return out, st


def float_run(graph: Graph, codes: Sequence[tuple[int, int]],
              probe: dict[str, list[float]] | None = None) -> list[tuple[int, int]]:
    """The float64 reference controller on ADC codes (docs/reference.md), DAC codes per step.

    ``probe`` maps node names to lists that receive the node's value at every step."""
    v: dict[str, float] = {}
    for n in graph.consts:
        assert n.value is not None
        v[n.name] = n.value
    for n in graph.delays:
        v[n.name] = 0.0
    out: list[tuple[int, int]] = []
    for k, (cm, cs) in enumerate(codes):
        ins = dict(zip((n.name for n in graph.inputs), (cm, cs), strict=True))
        for n in graph:
            if n.op is Op.INPUT:
                v[n.name] = float(ins[n.name])
            elif n.op is Op.DELAY:
                if n.prime and k == 0:
                    v[n.name] = v[n.args[0]]
            elif n.op not in SOURCES:
                r = float_node(graph, n, v)
                if n.io is not None and n.io.float_quantize:
                    half = 2 ** (n.io.bits - 1)
                    r = float(min(max(math.floor(r + 0.5), -half), half - 1))
                v[n.name] = r
        out.append((int(v[graph.outputs[0]]), int(v[graph.outputs[1]])))
        if probe is not None:
            for name, lst in probe.items():
                lst.append(v[name])
        for d in graph.delays:
            v[d.name] = v[d.args[0]]
    return out


def float_node(graph: Graph, n: Node, v: Mapping[str, float]) -> float:
    """One operation node in float64 on the values so far (Booleans 0.0 / 1.0)."""
    args = [v[a] for a in n.args if graph[a].op is not Op.TABLE]
    op = n.op
    if op in _FLOAT2:
        return float(_FLOAT2[op](args[0], args[1]))
    if op is Op.NEG:
        return -args[0]
    if op is Op.ABS:
        return abs(args[0])
    if op is Op.SIGN:
        return float((args[0] > 0.0) - (args[0] < 0.0))
    if op is Op.NOT:
        return 1.0 - args[0]
    if op is Op.SELECT:
        return args[1] if args[0] != 0.0 else args[2]
    if op is Op.CLAMP:
        return min(max(args[0], -args[1]), args[1])
    assert op in (Op.TVAL, Op.TDELTA, Op.TFRAC, Op.SEG), op
    table = graph[n.args[1]].table
    assert table is not None
    N = len(table)
    if op is Op.SEG:
        return float(max((j for j in range(1, N - 1) if args[0] >= table[j]), default=0))
    tc = min(max(args[0], 0.0), N - 1.0)
    i = min(int(math.floor(tc)), N - 2)
    if op is Op.TVAL:
        return table[i]
    if op is Op.TDELTA:
        return table[i + 1] - table[i]
    return tc - i


_FLOAT2: dict[Op, Callable[[float, float], Any]] = {
    Op.ADD: lambda a, b: a + b, Op.SUB: lambda a, b: a - b, Op.MUL: lambda a, b: a * b,
    Op.MIN: min, Op.MAX: max, Op.AND: lambda a, b: a != 0.0 and b != 0.0,
    Op.OR: lambda a, b: a != 0.0 or b != 0.0, **_COMPARE}
