"""The exact result of every operation: its fraction bits, the operands' alignment shifts, and
the range of integers it can take (the lowering's width rules, one place per op).

Integers are raw values at a word's fraction bits F (value = raw · 2^−F). An operation reads
its operands shifted left by their alignment (so that they share the exact result's fraction
bits where the op adds, compares or chooses between them) and computes its exact result:

===================  ===================  ====================================================
op                   exact fraction bits  operand shifts
===================  ===================  ====================================================
ADD, SUB, CLAMP,     max(Fa, Fb)          each to F
MIN, MAX, compares
SELECT c, a, b       max(Fa, Fb)          c: none (a Boolean); a, b to F
MUL                  Fa + Fb              none
NEG, ABS             Fa                   none
SIGN                 0                    none (−1, 0 or 1: an integer)
TVAL, TDELTA         the table's          t: by −Ft when Ft < 0 (the index word has F ≥ 0
                                          fraction bits); the table: none
TFRAC                max(Ft, 0)           as TVAL
SEG t, xs            0                    t and the breakpoints xs to max(Ft, Fxs)
AND, OR, NOT         0                    none (one-bit Booleans)
===================  ===================  ====================================================

The look-up table's index (TVAL, TDELTA, TFRAC), exactly: T = t · 2^shift at F = max(Ft, 0)
fraction bits, clamped to 0 … L with L = (N − 1) · 2^F; the grid point i = min(⌊T / 2^F⌋,
N − 2) and the fraction f = T − i · 2^F (0 ≤ f ≤ 2^F). TVAL is entry i, TDELTA entry i + 1 −
entry i (raw integers of the table's word), TFRAC is f.

The segment (SEG) of t among breakpoints xs (N ≥ 3, increasing), exactly: t and the entries
aligned to F = max(Ft, Fxs); the segment is the largest i in 1 … N − 2 with T ≥ X_i, else 0
(found by a tree of selects over the N − 2 comparisons, which quantized breakpoints keep
monotone: :mod:`.ir`).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..model.graph import BOOLEAN, COMPARE, TABLE_READS, Op

#: ops that read their (numeric) operands aligned to the exact result's fraction bits
ALIGNED = frozenset({Op.ADD, Op.SUB, Op.CLAMP, Op.MIN, Op.MAX}) | COMPARE

Range = tuple[int, int]


def exact_frac(op: Op, fracs: Sequence[int]) -> int:
    """Fraction bits of the exact result from the operands' (module doc)."""
    if op is Op.MUL:
        return fracs[0] + fracs[1]
    if op in (Op.NEG, Op.ABS):
        return fracs[0]
    if op is Op.SELECT:
        return max(fracs[1], fracs[2])
    if op in (Op.TVAL, Op.TDELTA):
        return fracs[1]
    if op is Op.TFRAC:
        return max(fracs[0], 0)
    if op in (Op.SIGN, Op.SEG) or (op in BOOLEAN and op not in COMPARE):
        return 0
    return max(fracs)


def shifts(op: Op, fracs: Sequence[int], F: int) -> list[int]:
    """Each operand's left shift (module doc)."""
    if op in ALIGNED:
        return [F - f for f in fracs]
    if op is Op.SELECT:
        return [0, F - fracs[1], F - fracs[2]]
    if op is Op.SEG:
        return [seg_frac(fracs) - f for f in fracs]
    if op in TABLE_READS:
        return [max(0, -fracs[0]), 0]
    return [0] * len(fracs)


def seg_frac(fracs: Sequence[int]) -> int:
    """Fraction bits SEG compares at: the index's and the breakpoints' (module doc)."""
    return max(fracs)


def seg_range(T: Range, xs: Sequence[int]) -> tuple[int, int, tuple[int, ...]]:
    """SEG's exact range 0 … N − 2 and what it holds: the aligned index T, the aligned
    breakpoints it compares with (xs[1] … xs[N − 2]) and the segments."""
    inner = xs[1:-1]
    return 0, len(xs) - 2, (*T, min(inner), max(inner), 0, len(xs) - 2)


def index_frac(t_frac: int) -> int:
    """Fraction bits of a table's aligned index word."""
    return max(t_frac, 0)


def exact_range(op: Op, ops: Sequence[Range], table: Sequence[int] = ()
                ) -> tuple[int, int, tuple[int, ...]]:
    """Extremes of the exact result over the aligned operand ranges ``ops``, and every value
    the cell holds on the way (operands, intermediate results); ``table``: the raw entries a
    table read reads."""
    A = ops[0]
    B = ops[1] if len(ops) > 1 else (0, 0)
    if op is Op.NEG:
        return -A[1], -A[0], (*A, -A[1], -A[0])
    if op is Op.ABS:
        lo = 0 if A[0] <= 0 <= A[1] else min(abs(A[0]), abs(A[1]))
        hi = max(abs(A[0]), abs(A[1]))
        return lo, hi, (*A, -A[0], -A[1])
    if op is Op.SIGN:  # the exact word holds −1, 0 and 1, whatever the operand's range
        return _sign(A[0]), _sign(A[1]), (_sign(A[0]), _sign(A[1]), -1, 1)
    if op is Op.MUL:
        prods = [x * y for x in A for y in B]
        return min(prods), max(prods), (*A, *B, min(prods), max(prods))
    if op is Op.ADD:
        return A[0] + B[0], A[1] + B[1], (*A, *B, A[0] + B[0], A[1] + B[1])
    if op is Op.SUB:
        return A[0] - B[1], A[1] - B[0], (*A, *B, A[0] - B[1], A[1] - B[0])
    if op is Op.CLAMP:
        # min(max(a, −lim), lim), lim > 0, is monotone in a, and in lim for each sign of a
        # (a per-axis limit is a range): the extremes are at the corners; the exact word
        # holds a, ±lim as well
        def clamp(a: int, b: int) -> int:
            return min(max(a, -b), b)
        lo = min(clamp(A[0], B[0]), clamp(A[0], B[1]))
        hi = max(clamp(A[1], B[0]), clamp(A[1], B[1]))
        return lo, hi, (*A, *B, -B[0], -B[1])
    if op is Op.MIN:
        return min(A[0], B[0]), min(A[1], B[1]), (*A, *B)
    if op is Op.MAX:
        return max(A[0], B[0]), max(A[1], B[1]), (*A, *B)
    if op is Op.SELECT:
        X, Y = ops[1], ops[2]
        return min(X[0], Y[0]), max(X[1], Y[1]), (*X, *Y)
    if op in COMPARE:
        return 0, 1, (*A, *B)
    if op in BOOLEAN:
        return 0, 1, (0, 1)
    assert op in TABLE_READS, op
    n = len(table)
    if op is Op.TVAL:
        vals = list(table[:-1])
    elif op is Op.TDELTA:
        vals = [table[i + 1] - table[i] for i in range(n - 1)]
    else:  # TFRAC: 0 … 2^F, F from the caller's index word
        raise ValueError("TFRAC's range depends on the index word: use frac_range()")
    return min(vals), max(vals), (min(vals), max(vals))


def _sign(x: int) -> int:
    return (x > 0) - (x < 0)


def frac_range(F: int) -> tuple[int, int, tuple[int, ...]]:
    """TFRAC's exact range: 0 … 2^F."""
    return 0, 1 << F, (0, 1 << F)


def index_bounds(T: Range, n: int, F: int) -> tuple[int, ...]:
    """Every value the index computation holds: the aligned index, the clamp limit L and
    the fraction (module doc)."""
    return (*T, (n - 1) << F, 0)
