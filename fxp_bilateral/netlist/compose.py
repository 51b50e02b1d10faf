"""The composite cells, written once: clamp, abs, sign, min/max, the table's index and the
segment of non-uniform breakpoints as comparisons, selects, negations and gates.

Both lowerings build them through an :class:`Emit`: the cell programs (:mod:`.ir`, on
integers in words: a temporary takes the word of the value it is made from, a literal the
word of the value it meets) and the float reference's programs (:mod:`.ir_float`, on
float64 values). A temporary is named by its tag (``<tag>_<cell>``); a destination given as
a value (the cell's own result) is written in place.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, TypeVar

R = TypeVar("R")


class Emit(Protocol[R]):
    """The primitives a composite is made of, appended to one cell's program in order; each
    returns the value it wrote (``dst``: a new temporary's tag, or a value to write)."""

    def neg(self, dst: str | R, a: R) -> R: ...

    def cmp(self, dst: str | R, op: str, a: R, b: R) -> R:
        """A Boolean: a ``op`` b, op one of < <= > >= == !=."""
        ...

    def select(self, dst: str | R, cond: R, a: R, b: R) -> R:
        """a when cond, else b (a new temporary in a's word)."""
        ...

    def gate(self, dst: str | R, op: str, a: R, b: R) -> R: ...

    def lit(self, value: float, like: R) -> R:
        """The literal ``value`` in the word of ``like``."""
        ...

    def report(self, cond: R) -> None: ...


def clamp(x: Emit[R], a: R, b: R, e: R) -> None:
    """e = a limited to −b … b; report whether it limited: lt = a < −b, low = lt ? −b : a,
    gt = a > b, e = gt ? b : low."""
    nb = x.neg("nl", b)
    gt, lt = x.cmp("gt", ">", a, b), x.cmp("lt", "<", a, nb)
    low = x.select("lw", lt, nb, a)
    x.select(e, gt, b, low)
    x.report(x.gate("lim", "or", gt, lt))


def absolute(x: Emit[R], a: R, e: R) -> None:
    """e = a < 0 ? −a : a."""
    na = x.neg("na", a)
    x.select(e, x.cmp("lt", "<", a, x.lit(0, a)), na, a)


def sign(x: Emit[R], a: R, e: R) -> None:
    """e = a < 0 ? −1 : (a > 0 ? 1 : 0), in e's word."""
    zero = x.lit(0, a)
    gt, lt = x.cmp("gt", ">", a, zero), x.cmp("lt", "<", a, zero)
    sp = x.select("sp", gt, x.lit(1, e), x.lit(0, e))
    x.select(e, lt, x.lit(-1, e), sp)


def min_max(x: Emit[R], a: R, b: R, e: R, smaller: bool) -> None:
    """e = the smaller (min) or larger (max) of a and b: c = a < b, then a select."""
    lt = x.cmp("lt", "<", a, b)
    x.select(e, lt, *((a, b) if smaller else (b, a)))


def table_index(x: Emit[R], t: R, last: float, top: float, grid: Callable[[R], R]
                ) -> tuple[R, R]:
    """(tc, gi) of a table read: the index t clamped to 0 … ``last`` (the last entry's
    index, in t's units), its grid point ``grid(tc)`` limited to ``top`` (the last
    segment's)."""
    ln = x.cmp("ln", "<", t, x.lit(0, t))
    tl = x.select("tl", ln, x.lit(0, t), t)
    gl = x.cmp("gl", ">", tl, x.lit(last, t))
    tc = x.select("tc", gl, x.lit(last, t), tl)
    g0 = grid(tc)
    gt = x.cmp("gt", ">", g0, x.lit(top, g0))
    return tc, x.select("gi", gt, x.lit(top, g0), g0)


def segment(x: Emit[R], t: R, breakpoints: Sequence[float], e: R) -> None:
    """e = the largest j in 1 … N − 2 with t ≥ x_j (0 if none): N − 2 comparisons, then a
    balanced tree of selects ⌈log2(N − 1)⌉ deep — over j … k, c_m ? (m … k) : (j … m − 1),
    m the middle, a leaf its literal."""
    n = len(breakpoints)
    ge = {j: x.cmp(f"ge{j}", ">=", t, x.lit(breakpoints[j], t)) for j in range(1, n - 1)}

    def tree(lo: int, hi: int, dst: str | R) -> R:
        if lo == hi:
            return x.lit(lo, e)
        m = (lo + hi + 1) // 2
        up, down = tree(m, hi, f"su{m}"), tree(lo, m - 1, f"sl{m}")
        return x.select(dst, ge[m], up, down)

    tree(0, n - 2, e)
