"""Double-word integers for the compiled design kernels: a cell whose exact intermediates
need more than 62 bits (up to the netlist's 128) computed in two int64 words.

A wide value is a pair of int64 locals ``(hw, lw)``: value = hw·2^64 + (lw read as
unsigned), hw signed. numba's int64 arithmetic wraps modulo 2^64 (no overflow traps), which
every statement below relies on; unsigned comparison is the signed one with the sign bits
flipped. Every shift amount is a literal of the design (no variable shifts), so each cell is
straight-line code. Words of nodes stay int64 (a word is at most 64 bits): a cell loads its
operands from int64, computes wide, quantizes and stores the low word, which after the range
check or by the netlist's range analysis holds the exact result.

Each function returns source lines; names are the kernel's locals.
"""

from __future__ import annotations

#: −2^63 as an int64 literal expression (XOR with it flips the sign bit: unsigned order)
SIGN = "(-9223372036854775807 - 1)"


def mask(n: int) -> int:
    """The low n bits (1 ≤ n ≤ 63) as a non-negative int64 literal."""
    assert 1 <= n <= 63
    return (1 << n) - 1


def lsr(x: str, s: int) -> str:
    """Logical right shift of an int64 bit pattern by 1 ≤ s ≤ 63."""
    return f"(({x} >> {s}) & {mask(64 - s)})"


def ult(a: str, b: str) -> str:
    """a < b read as unsigned 64-bit words."""
    return f"(({a}) ^ {SIGN}) < (({b}) ^ {SIGN})"


def split(v: int) -> tuple[int, int]:
    """A Python integer of at most 128 signed bits as (hw, lw): hw = floor(v / 2^64), lw the low
    64 bits (an int64 bit pattern)."""
    assert -(1 << 127) <= v < (1 << 127), v
    lo = v & ((1 << 64) - 1)
    lo = lo - (1 << 64) if lo >= 1 << 63 else lo
    return v >> 64, lo


def lit(v: int) -> str:
    """An int64 literal numba types as int64 (−2^63 written as an expression)."""
    return SIGN if v == -(1 << 63) else f"({v})"


def load(hw: str, lw: str, x: str, s: int) -> list[str]:
    """(hw, lw) = x·2^s for an int64 x (an operand aligned by s ≥ 0; fits 128 bits)."""
    if s == 0:
        return [f"{lw} = {x}", f"{hw} = {lw} >> 63"]
    if s < 64:
        return [f"{hw} = ({x}) >> {64 - s}", f"{lw} = ({x}) << {s}"]
    return [f"{hw} = ({x}) << {s - 64}", f"{lw} = 0"]


def const(hw: str, lw: str, v: int) -> list[str]:
    ch, cl = split(v)
    return [f"{hw} = {lit(ch)}", f"{lw} = {lit(cl)}"]


def add(hw: str, lw: str, ah: str, al: str, bh: str, bl: str) -> list[str]:
    """(hw, lw) = a + b (the carry out of the low words by unsigned comparison)."""
    return [f"wl_ = {al} + {bl}", f"{hw} = {ah} + {bh} + (1 if {ult('wl_', al)} else 0)",
            f"{lw} = wl_"]


def sub(hw: str, lw: str, ah: str, al: str, bh: str, bl: str) -> list[str]:
    """(hw, lw) = a − b."""
    return [f"wl_ = {al} - {bl}", f"{hw} = {ah} - {bh} - (1 if {ult(al, bl)} else 0)",
            f"{lw} = wl_"]


def neg(hw: str, lw: str, ah: str, al: str) -> list[str]:
    """(hw, lw) = −a."""
    return [f"{hw} = -{ah} - (1 if {al} != 0 else 0)", f"{lw} = -{al}"]


def mul(hw: str, lw: str, x: str, y: str) -> list[str]:
    """(hw, lw) = x·y for int64 x, y: the unsigned high word from 32-bit limbs, corrected for
    the operands' signs (hw = umulhi − (x < 0 ? y : 0) − (y < 0 ? x : 0))."""
    m = mask(32)
    return [f"mx_ = {x}", f"my_ = {y}",
            f"x0_ = mx_ & {m}", f"x1_ = {lsr('mx_', 32)}",
            f"y0_ = my_ & {m}", f"y1_ = {lsr('my_', 32)}",
            "p00_ = x0_ * y0_", "p01_ = x0_ * y1_", "p10_ = x1_ * y0_", "p11_ = x1_ * y1_",
            f"mid_ = {lsr('p00_', 32)} + (p01_ & {m}) + (p10_ & {m})",
            f"{hw} = p11_ + {lsr('p01_', 32)} + {lsr('p10_', 32)} + (mid_ >> 32)",
            "if mx_ < 0:", f"    {hw} = {hw} - my_", "if my_ < 0:", f"    {hw} = {hw} - mx_",
            f"{lw} = mx_ * my_"]


def less(ah: str, al: str, bh: str, bl: str) -> str:
    """a < b (signed, 128 bits), an expression."""
    return f"({ah} < {bh} or ({ah} == {bh} and {ult(al, bl)}))"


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


def shr(hw: str, lw: str, s: int) -> list[str]:
    """(hw, lw) = floor((hw, lw) / 2^s), s ≥ 1 (arithmetic)."""
    if s < 64:
        return [f"{lw} = {lsr(lw, s)} | ({hw} << {64 - s})", f"{hw} = {hw} >> {s}"]
    if s == 64:
        return [f"{lw} = {hw}", f"{hw} = {hw} >> 63"]
    return [f"{lw} = {hw} >> {s - 64}", f"{hw} = {hw} >> 63"]


def shl(hw: str, lw: str, s: int) -> list[str]:
    """(hw, lw) = (hw, lw)·2^s, s ≥ 1 (the result fits 128 bits)."""
    if s < 64:
        return [f"{hw} = ({hw} << {s}) | {lsr(lw, 64 - s)}", f"{lw} = {lw} << {s}"]
    return [f"{hw} = {lw} << {s - 64}", f"{lw} = 0"]


def bit(hw: str, lw: str, n: int) -> str:
    """Bit n of (hw, lw), 0 or 1, an expression."""
    return f"(({lw} >> {n}) & 1)" if n < 64 else f"(({hw} >> {n - 64}) & 1)"
