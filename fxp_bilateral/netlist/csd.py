"""Products by a constant as shift-adds: ``[hardware] const_mult``.

A product ``x · K`` by a constant K of few non-zero signed digits needs no multiplier: with K
in canonical signed-digit form (CSD, the non-adjacent form: digits −1, 0, +1, no two non-zero
digits side by side, the fewest non-zero digits of any signed-digit form), K = Σ sᵢ·2^eᵢ and
x · K = Σ sᵢ·(x << eᵢ): n non-zero digits, n − 1 adders in a balanced tree of ⌈log₂ n⌉
levels. The HDL computes every term and every partial sum on the product's exact word (the
exact product fits it; two's complement sums are exact modulo 2^width, so a partial sum
that overflows the word on the way still gives the exact product): **bit-exact by
construction**, and the same cycle as the DSP48E it replaces (issued in its stage, the sum in
the product register at the stage's end), so the schedule, the latency and every other
signal are unchanged.

``const_mult``:

* ``dsp`` (the default): every product on a multiplier (DSP48E), as LabVIEW FPGA maps them;
* ``csd``: every product by a constant a shift-add;
* ``auto``: a shift-add where it saves a DSP48E (the product needs at least one) and its
  adder tree is at most :data:`AUTO_MAX_LEVELS` adders deep (K with at most 4 non-zero
  digits): two carry-chain adders of a product's width (at ≤ 49 bits, the default design's
  widest product word: 2 × (0.8 + 13 × 0.1) ns in the hardware report's delay model) settle
  within the 4.5 ns of the DSP48E multiply they replace, so the product's stage does not get
  longer. Only the depth is checked, not the width.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import CONST_MULT

__all__ = ["AUTO_MAX_LEVELS", "CONST_MULT", "Digit", "ShiftAdd", "shift_add_of",
           "signed_digits"]
from .netlist import Cell, Kind, Netlist

#: ``auto``: the deepest adder tree a shift-add may have (module doc)
AUTO_MAX_LEVELS = 2


@dataclass(frozen=True)
class Digit:
    """One non-zero signed digit of a constant: ``sign · 2^shift``."""

    sign: int  #: +1 or −1
    shift: int


def signed_digits(k: int) -> tuple[Digit, ...]:
    """The canonical signed-digit (non-adjacent) form of ``k``, lowest digit first: the
    fewest non-zero digits with Σ sign·2^shift = k (empty for 0)."""
    out = []
    e = 0
    while k:
        if k & 1:
            d = 2 - (k & 3)  # +1 when k ≡ 1 (mod 4), −1 when k ≡ 3: the next bit is free
            out.append(Digit(d, e))
            k -= d
        k >>= 1
        e += 1
    return tuple(out)


@dataclass(frozen=True)
class ShiftAdd:
    """A product computed as a shift-add: the variable operand (its index in the cell's
    operands) times the constant's signed digits."""

    node: str
    operand: int  #: index of the variable operand (the other one is the constant)
    const: str
    digits: tuple[Digit, ...]

    @property
    def adders(self) -> int:
        """Adders (or subtractors) of the tree: one fewer than the terms."""
        return max(0, len(self.digits) - 1)

    @property
    def levels(self) -> int:
        """Adder levels of the balanced tree: ⌈log₂ n⌉."""
        return (len(self.digits) - 1).bit_length() if self.digits else 0


def shift_add_of(nl: Netlist, c: Cell) -> ShiftAdd | None:
    """The shift-add of a product (a cell whose program multiplies, :func:`.ir.products`) by
    one non-zero constant (None: a product of two variables, or by 0, or by a per-axis
    constant: the axes' values share one multiplier)."""
    a, b = c.operands
    if (a.kind is Kind.CONST) == (b.kind is Kind.CONST):
        return None
    i, k = (1, a.src) if a.kind is Kind.CONST else (0, b.src)
    const = next(x for x in nl.consts if x.name == k)
    if const.per_axis:
        return None
    return ShiftAdd(c.name, i, k, signed_digits(const.raw)) if const.raw else None
