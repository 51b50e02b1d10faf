"""The cell programs (:mod:`.ir`) spelled in Python on Python integers: exact, slow, the
primitives' meaning written once more as plain code (every other spelling is tested against
this one and against :func:`fxp_bilateral.fixedpoint.fxtype.requantize`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import assert_never

from .ir import (
    Add,
    Align,
    Compare,
    FitTo,
    Gate,
    Lit,
    Mul,
    Neg,
    Prim,
    Ref,
    Report,
    RomRead,
    RoundTo,
    Select,
    ShiftDown,
    Sub,
    Tmp,
    Val,
    programs,
    roms,
)
from .netlist import Netlist, Prime
from .steps import Saturate, ShiftLeft, ShiftRight, Wrap

_CMP = {"<": int.__lt__, "<=": int.__le__, ">": int.__gt__, ">=": int.__ge__,
        "==": int.__eq__, "!=": int.__ne__}


@dataclass
class State:
    """Values of one run: netlist values by name, temporaries by name, the sticky flags (first
    step, count per flag bit) and whether a clamp limited its operand this step."""

    values: dict[str, int] = field(default_factory=dict)
    first: dict[int, int] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    high: dict[int, int] = field(default_factory=dict)  #: of the counts, those above the range
    sat: bool = False


def read(st: State, r: Ref, tmps: dict[str, int]) -> int:
    if isinstance(r, Lit):
        return r.value
    if isinstance(r, Tmp):
        return tmps[r.name]
    return st.values[r.name]


def execute(p: Prim, st: State, tmps: dict[str, int], rom: dict[str, tuple[int, ...]],
            k: int) -> None:
    """One primitive; every temporary is checked to lie in its word (the netlist's range
    analysis, which every other spelling relies on)."""
    def rd(r: Ref) -> int:
        return read(st, r, tmps)

    def put(d: Tmp | Val, v: int) -> None:
        if isinstance(d, Val):
            st.values[d.name] = v
            return
        assert d.word.raw_min <= v <= d.word.raw_max, (d, v)
        tmps[d.name] = v

    match p:
        case Align(dst=d, src=s, shift=sh):
            put(d, rd(s) << sh)
        case Add(dst=d, a=a, b=b):
            put(d, rd(a) + rd(b))
        case Sub(dst=d, a=a, b=b):
            put(d, rd(a) - rd(b))
        case Neg(dst=d, a=a):
            put(d, -rd(a))
        case Mul(dst=d, a=a, b=b):
            put(d, rd(a) * rd(b))
        case Compare(dst=d, op=op, a=a, b=b):
            put(d, int(_CMP[op](rd(a), rd(b))))
        case Gate(dst=d, op=op, a=a, b=b):
            x = rd(a)
            if b is None:  # not
                put(d, 1 - x)
            else:
                y = rd(b)
                put(d, int(bool(x and y) if op == "and" else bool(x or y)))
        case Select(dst=d, cond=c, a=a, b=b):
            put(d, rd(a) if rd(c) else rd(b))
        case ShiftDown(dst=d, a=a, n=n):
            put(d, rd(a) >> n)
        case RomRead(dst=d, rom=name, index=i):
            put(d, rom[name][rd(i)])
        case RoundTo(dst=d, a=a, bias=bias, rounding=r):
            t = rd(a)
            if bias is not None:
                t = t + bias.const + ((t >> bias.odd_bit) & 1 if bias.odd_bit is not None
                                      else 0)
            if isinstance(r, ShiftRight):
                t = t >> r.n
            elif isinstance(r, ShiftLeft):
                t = t << r.n
            put(d, t)
        case FitTo(dst=d, a=a, check=check, fit=fit):
            t = rd(a)
            if check is not None and (t < check.lo or t > check.hi):
                st.counts[check.flag] = st.counts.get(check.flag, 0) + 1
                if t > check.hi:
                    st.high[check.flag] = st.high.get(check.flag, 0) + 1
                st.first.setdefault(check.flag, k)
                if isinstance(fit, Saturate):
                    t = fit.hi if t > fit.hi else fit.lo
                elif isinstance(fit, Wrap):
                    t = ((t - fit.lo) % fit.modulus) + fit.lo
            put(d, t)
        case Report(cond=c):
            st.sat = st.sat or bool(rd(c))
        case _:
            assert_never(p)


def run(nl: Netlist, codes: Sequence[Sequence[int]], axis: int = 0
        ) -> tuple[list[tuple[int, ...]], State]:
    """The controller on input codes (one row per step: every input's code), on ``axis`` of
    the device (its per-axis constants): the output codes per step and the final state
    (sticky flags: first step and count per bit)."""
    st = State()
    for c in nl.consts:
        st.values[c.name] = c.raw_at(axis)
    for r in nl.registers:
        st.values[r.name] = r.reset
    progs = {p.name: p for p in programs(nl)}
    rom = {r.name: r.words for r in roms(nl)}
    out: list[tuple[int, ...]] = []
    for k, row in enumerate(codes):
        for i, v in zip(nl.inputs, row, strict=True):
            st.values[i.name] = int(v)
        st.sat = False
        for s in nl.order:
            if isinstance(s, Prime):
                if k == 0:
                    st.values[s.register] = st.values[s.src]
                continue
            tmps: dict[str, int] = {}
            for p in progs[s.name].prims:
                execute(p, st, tmps, rom, k)
        out.append(tuple(st.values[o] for o in nl.outputs))
        new = {r.name: st.values[r.src] for r in nl.registers}
        st.values.update(new)
    return out, st
