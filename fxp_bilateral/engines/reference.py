"""A plain, node-by-node reference evaluator of the graph (slow; for tests and checks).

Independent of the compiled engines: it walks :class:`~fxp_bilateral.model.graph.Graph`
directly and quantizes with :func:`fxp_bilateral.fixedpoint.fxtype.requantize` (Python
integers), or evaluates in float64 with the float reference's DAC rounding. The compiled
engines must match it bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..fixedpoint.design import Design
from ..fixedpoint.fxtype import requantize
from ..model.graph import Graph, Op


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
    F = max(fa, fb)
    A, B = a << (F - fa), b << (F - fb)
    if op is Op.ADD:
        return A + B, F
    if op is Op.SUB:
        return A - B, F
    assert op is Op.CLAMP
    return min(max(A, -B), B), F


def fixed_run(design: Design, codes: Sequence[tuple[int, int]]) -> tuple[
        list[tuple[int, int]], ReferenceState]:
    """Evaluate the bit-accurate controller on ADC codes; DAC codes per step and state."""
    g = design.graph
    st = ReferenceState()
    for n in g.consts:
        st.values[n.name] = design.const_raw[n.name]
    for n in g.delays:
        st.values[n.name] = 0
    out: list[tuple[int, int]] = []
    for k, (cm, cs) in enumerate(codes):
        v = st.values
        ins = dict(zip((n.name for n in g.inputs), (cm, cs), strict=True))
        for n in g:
            if n.op is Op.INPUT:
                v[n.name] = int(ins[n.name])
            elif n.op is Op.DELAY:
                if n.prime and k == 0:
                    v[n.name] = v[n.args[0]]
            elif n.quantizes:
                fa = design.fx(n.args[0]).frac
                a = int(v[n.args[0]])
                if len(n.args) > 1:
                    fb, b = design.fx(n.args[1]).frac, int(v[n.args[1]])
                else:
                    fb, b = 0, 0
                t, F = _exact(n.op, fa, fb, a, b)
                nt = design.type_of(n.name)
                r, ovf = requantize(t, F, nt.fx, nt.rnd, nt.ovf)
                if ovf:
                    st.overflow_counts[n.name] = st.overflow_counts.get(n.name, 0) + 1
                    st.overflow_first.setdefault(n.name, k)
                v[n.name] = r
        out.append((int(v[g.outputs[0]]), int(v[g.outputs[1]])))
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
            elif n.quantizes:
                a = v[n.args[0]]
                b = v[n.args[1]] if len(n.args) > 1 else 0.0
                if n.op is Op.MUL:
                    r = a * b
                elif n.op is Op.ADD:
                    r = a + b
                elif n.op is Op.SUB:
                    r = a - b
                elif n.op is Op.NEG:
                    r = -a
                else:
                    r = min(max(a, -b), b)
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
