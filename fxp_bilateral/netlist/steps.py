"""The primitive steps a cell's quantization is lowered into: the one place of the rules.

A cell's exact result ``e`` (a signed integer at the exact word's fraction bits) becomes the
node's raw value through at most four steps, in this order. Every engine and every emitter
spells these steps and nothing else: none of them knows a rounding or overflow *mode*.

============  =====================================================================
step          what it computes
============  =====================================================================
AddBias       ``t = e + const`` (``+ bit odd_bit of e`` when ``odd_bit`` is set), a
              signed ``width``-bit value; precedes a right shift
ShiftRight    ``r = floor(t / 2^n)`` (arithmetic shift), as the signed ``width``-bit
              rounded word
ShiftLeft     ``r = t · 2^n`` (exact), as the signed ``width``-bit rounded word
Keep          ``r = t`` as the signed ``width``-bit rounded word (no fraction bits drop)
CheckRange    ``ov = r < lo or r > hi``: sets the cell's sticky flag
Saturate      the result is ``hi`` when ``r > hi``, ``lo`` when ``r < lo``, else ``r``
Wrap          the result is the low ``width`` bits of ``r`` read in the out word's
              signedness, i.e. ``((r − lo) mod 2^width) + lo``
============  =====================================================================

Rounding (:func:`quantizer`): by ``shift = frac_exact − frac_out``; ``shift > 0`` drops
``shift`` bits: truncate (floor) adds no bias, half-up adds ``2^(shift−1)``, half-even adds
``2^(shift−1) − 1`` and the lowest kept bit (bit ``shift`` of e), so a tie rounds up exactly
when the kept part is odd; then the floor shift. ``shift < 0`` is an exact left shift.
Fitting: a cell whose rounded values can leave the out word's range gets a CheckRange and,
by its overflow mode, a Saturate or a Wrap; one that cannot gets neither (its rounded value
is the raw value). The result is always the low ``out.width`` bits of the final value.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fixedpoint.fxtype import Overflow, Round


@dataclass(frozen=True)
class AddBias:
    """``t = e + const`` (+ bit ``odd_bit`` of e when set), in ``width`` signed bits."""

    const: int
    odd_bit: int | None
    width: int


@dataclass(frozen=True)
class ShiftRight:
    """``r = floor(t / 2^n)``, n ≥ 1, as the signed ``width``-bit rounded word."""

    n: int
    width: int


@dataclass(frozen=True)
class ShiftLeft:
    """``r = t · 2^n``, n ≥ 1 (exact), as the signed ``width``-bit rounded word."""

    n: int
    width: int


@dataclass(frozen=True)
class Keep:
    """``r = t`` (no rounding), as the signed ``width``-bit rounded word."""

    width: int


@dataclass(frozen=True)
class CheckRange:
    """``ov = r < lo or r > hi``: the cell's sticky overflow flag ``flag``."""

    lo: int
    hi: int
    flag: int


@dataclass(frozen=True)
class Saturate:
    """``hi`` when ``r > hi``, ``lo`` when ``r < lo``, else ``r``."""

    lo: int
    hi: int


@dataclass(frozen=True)
class Wrap:
    """The low ``width`` bits of ``r`` in the out word's signedness:
    ``((r − lo) mod modulus) + lo`` with ``modulus = 2^width``."""

    width: int
    lo: int

    @property
    def modulus(self) -> int:
        return 1 << self.width


Rounding = ShiftRight | ShiftLeft | Keep
Fit = Saturate | Wrap
QStep = AddBias | ShiftRight | ShiftLeft | Keep | CheckRange | Saturate | Wrap


@dataclass(frozen=True)
class Quantizer:
    """A cell's quantization as steps (module doc); ``bias`` and the fit may be absent."""

    bias: AddBias | None
    rounding: Rounding
    check: CheckRange | None
    fit: Fit | None

    @property
    def steps(self) -> tuple[QStep, ...]:
        """The steps in evaluation order."""
        out: list[QStep] = [] if self.bias is None else [self.bias]
        out.append(self.rounding)
        if self.check is not None and self.fit is not None:
            out += [self.check, self.fit]
        return tuple(out)

    @property
    def shift(self) -> int:
        """Fraction bits dropped (> 0) or added (< 0)."""
        r = self.rounding
        return r.n if isinstance(r, ShiftRight) else -r.n if isinstance(r, ShiftLeft) else 0

    @property
    def saturates(self) -> bool:
        return isinstance(self.fit, Saturate)


def rounding_bias(shift: int, rnd: Round) -> tuple[int, int | None] | None:
    """(constant, odd bit) of the bias added before a floor shift by ``shift`` bits, or None
    (truncate, or no bits dropped)."""
    if shift <= 0 or rnd is Round.TRUNCATE:
        return None
    half = 1 << (shift - 1)
    if rnd is Round.HALF_UP:
        return half, None
    return half - 1, shift


def quantizer(shift: int, rnd: Round, ovf: Overflow, round_width: int, rounded_width: int,
              lo: int, hi: int, out_width: int, can_overflow: bool, flag: int) -> Quantizer:
    """The steps of one cell (module doc); widths come from the lowering's range analysis."""
    b = rounding_bias(shift, rnd)
    bias = None if b is None else AddBias(b[0], b[1], round_width)
    rounding: Rounding
    if shift > 0:
        rounding = ShiftRight(shift, rounded_width)
    elif shift < 0:
        rounding = ShiftLeft(-shift, rounded_width)
    else:
        rounding = Keep(rounded_width)
    if not can_overflow:
        return Quantizer(bias, rounding, None, None)
    fit: Fit = Saturate(lo, hi) if ovf is Overflow.SATURATE else Wrap(out_width, lo)
    return Quantizer(bias, rounding, CheckRange(lo, hi, flag), fit)


def bias_bound(shift: int, rnd: Round) -> int:
    """The largest bias a rounding adds (to size the biased word): 0 for truncate."""
    b = rounding_bias(shift, rnd)
    return 0 if b is None else b[0] + (1 if b[1] is not None else 0)
