"""Double-word integers for the compiled design kernels: a cell whose exact intermediates
need more than 62 bits (up to the netlist's 128) computed in two 64-bit words.

A wide value is a pair of **uint64** locals ``(hw, lw)``: value = (hw read as signed)·2^64 +
lw. Every add, subtract and multiply of the words is unsigned, because numba marks signed
integer arithmetic ``nsw`` (no signed wrap) for LLVM: a signed int64 result that wraps is
undefined there, and LLVM does exploit it (a 32-bit limb squared, 2^64 − 2^54 + 2^42, read as
a signed product that cannot wrap, gave a high word off by 2^32). Unsigned arithmetic wraps
modulo 2^64 by definition. The only signed operations are the arithmetic right shifts of the
high word and the signed comparison of high words (``_I``: the word read as int64, a bit
cast), neither of which can overflow. Every literal is a uint64 (``_U``: numba would type an
expression mixing uint64 and int64 as float64). Every shift amount is a literal of the design
(no variable shifts), so each cell is straight-line code. Words of nodes stay int64 (a word is
at most 64 bits): a cell loads its int64 operands into double words, computes, quantizes and
stores the low word read as int64, which after the range check or by the netlist's range
analysis holds the exact result.

Each function returns source lines; names are the kernel's locals; ``_U`` and ``_I`` are
``numpy.uint64`` and ``numpy.int64`` in the kernel module.
"""

from __future__ import annotations

from .pysource import Stmt, block

M64 = (1 << 64) - 1


def mask(n: int) -> str:
    """The low n bits (1 ≤ n ≤ 64) as a uint64 literal."""
    assert 1 <= n <= 64
    return ulit((1 << n) - 1)


def ulit(v: int) -> str:
    """The 64-bit pattern of v (any integer, taken modulo 2^64) as a uint64 literal."""
    return f"_U({v & M64})"


def split(v: int) -> tuple[int, int]:
    """A Python integer of at most 128 signed bits as (hw, lw): hw = floor(v / 2^64) (signed),
    lw the low 64 bits as a signed int64 bit pattern."""
    assert -(1 << 127) <= v < (1 << 127), v
    lo = v & M64
    lo = lo - (1 << 64) if lo >= 1 << 63 else lo
    return v >> 64, lo


def lit(v: int) -> str:
    """An int64 literal numba types as int64 (−2^63 written as an expression)."""
    return "(-9223372036854775807 - 1)" if v == -(1 << 63) else f"({v})"


def load(hw: str, lw: str, x: str, s: int) -> list[Stmt]:
    """(hw, lw) = x·2^s for an int64 expression x (an operand aligned by 0 ≤ s < 128; the
    result fits 128 bits)."""
    if s == 0:
        return [f"{lw} = _U({x})", f"{hw} = _U(({x}) >> 63)"]
    if s < 64:
        return [f"{hw} = _U(({x}) >> {64 - s})", f"{lw} = _U({x}) << {ulit(s)}"]
    return [f"{hw} = _U({x}) << {ulit(s - 64)}", f"{lw} = {ulit(0)}"]


def const(hw: str, lw: str, v: int) -> list[Stmt]:
    """(hw, lw) = v, folded in Python (a constant operand aligned, a rounding bias)."""
    ch, cl = split(v)
    return [f"{hw} = {ulit(ch)}", f"{lw} = {ulit(cl)}"]


def carry(cond: str) -> str:
    return f"({ulit(1)} if {cond} else {ulit(0)})"


def add(hw: str, lw: str, ah: str, al: str, bh: str, bl: str) -> list[Stmt]:
    """(hw, lw) = a + b (the carry out of the low words: the sum wrapped below an operand)."""
    return [f"wl_ = {al} + {bl}", f"{hw} = {ah} + {bh} + {carry(f'wl_ < {al}')}",
            f"{lw} = wl_"]


def sub(hw: str, lw: str, ah: str, al: str, bh: str, bl: str) -> list[Stmt]:
    """(hw, lw) = a − b."""
    return [f"wl_ = {al} - {bl}", f"{hw} = {ah} - {bh} - {carry(f'{al} < {bl}')}",
            f"{lw} = wl_"]


def neg(hw: str, lw: str, ah: str, al: str) -> list[Stmt]:
    """(hw, lw) = −a."""
    z = ulit(0)
    return [f"{hw} = {z} - {ah} - {carry(f'{al} != {z}')}", f"{lw} = {z} - {al}"]


def mul(hw: str, lw: str, x: str, y: str) -> list[Stmt]:
    """(hw, lw) = x·y for int64 expressions x, y (a square too): the unsigned high word from
    32-bit limbs, corrected for the operands' signs (hw = umulhi − (x < 0 ? y : 0) − (y < 0 ?
    x : 0), modulo 2^64)."""
    m, s32 = mask(32), ulit(32)
    return [f"mx_ = _U({x})", f"my_ = _U({y})",
            f"x0_ = mx_ & {m}", f"x1_ = mx_ >> {s32}",
            f"y0_ = my_ & {m}", f"y1_ = my_ >> {s32}",
            "p00_ = x0_ * y0_", "p01_ = x0_ * y1_", "p10_ = x1_ * y0_", "p11_ = x1_ * y1_",
            f"mid_ = (p00_ >> {s32}) + (p01_ & {m}) + (p10_ & {m})",
            f"{hw} = p11_ + (p01_ >> {s32}) + (p10_ >> {s32}) + (mid_ >> {s32})",
            block(f"if ({x}) < 0:", f"{hw} = {hw} - my_"),
            block(f"if ({y}) < 0:", f"{hw} = {hw} - mx_"), f"{lw} = mx_ * my_"]


def less(ah: str, al: str, bh: str, bl: str) -> str:
    """a < b (signed, 128 bits), an expression."""
    return f"(_I({ah}) < _I({bh}) or ({ah} == {bh} and {al} < {bl}))"


def compare(op: str, ah: str, al: str, bh: str, bl: str) -> str:
    """a op b for op in < <= > >= == !=, an expression."""
    if op == "<":
        return less(ah, al, bh, bl)
    if op == ">":
        return less(bh, bl, ah, al)
    if op == "<=":
        return f"(not {less(bh, bl, ah, al)})"
    if op == ">=":
        return f"(not {less(ah, al, bh, bl)})"
    if op == "==":
        return f"({ah} == {bh} and {al} == {bl})"
    return f"({ah} != {bh} or {al} != {bl})"


def shr(hw: str, lw: str, s: int) -> list[Stmt]:
    """(hw, lw) = floor((hw, lw) / 2^s), 1 ≤ s < 128 (arithmetic)."""
    if s < 64:
        return [f"{lw} = ({lw} >> {ulit(s)}) | ({hw} << {ulit(64 - s)})",
                f"{hw} = _U(_I({hw}) >> {s})"]
    if s == 64:
        return [f"{lw} = {hw}", f"{hw} = _U(_I({hw}) >> 63)"]
    return [f"{lw} = _U(_I({hw}) >> {s - 64})", f"{hw} = _U(_I({hw}) >> 63)"]


def shl(hw: str, lw: str, s: int) -> list[Stmt]:
    """(hw, lw) = (hw, lw)·2^s, 1 ≤ s < 128 (modulo 2^128)."""
    if s < 64:
        return [f"{hw} = ({hw} << {ulit(s)}) | ({lw} >> {ulit(64 - s)})",
                f"{lw} = {lw} << {ulit(s)}"]
    return [f"{hw} = {lw} << {ulit(s - 64)}", f"{lw} = {ulit(0)}"]


def bit(hw: str, lw: str, n: int) -> str:
    """Bit n of (hw, lw), 0 or 1 (uint64), an expression."""
    if n < 64:
        return f"(({lw} >> {ulit(n)}) & {ulit(1)})"
    return f"(({hw} >> {ulit(n - 64)}) & {ulit(1)})"
