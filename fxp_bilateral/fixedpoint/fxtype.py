"""Fixed-point types and exact quantization, LabVIEW FPGA compatible.

A type is ⟨signedness, WL, IWL⟩ as in LabVIEW FXP: ``value = raw · 2^(IWL−WL)``; IWL counts the
sign bit and may be negative or larger than WL. Every quantization here is computed with
integers only (Python ints, or numpy int64 where the widths provably allow it) and never goes
through float64: bit-accuracy never depends on float64.

A quantization first rounds the exact value to the type's fraction bits by a :class:`Round`
mode, then fits the result to the word length by an :class:`Overflow` mode, and reports whether
it saturated or wrapped (the sticky overflow bit, as LabVIEW's optional overflow status). The
semantics equal Xilinx ``ap_fixed<W,I,Q,O>`` with Q ∈ {AP_TRN, AP_RND, AP_RND_CONV} and
O ∈ {AP_SAT, AP_WRAP}.
"""

from __future__ import annotations

import math
import numbers
import operator
import re
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction

import numpy as np

from ..errors import UserError

__all__ = [
    "WL_MIN",
    "WL_MAX",
    "IWL_MIN",
    "IWL_MAX",
    "Round",
    "Overflow",
    "FxType",
    "parse_type",
    "requantize",
    "requantize_array",
    "int64_path",
    "quantize_fraction",
    "parse_decimal",
    "to_fraction",
    "to_decimal_str",
    "fraction_to_str",
    "hex_word",
]

#: word-length and integer-word-length limits of a type
WL_MIN, WL_MAX = 1, 64
IWL_MIN, IWL_MAX = -64, 128

_INT64_MIN = -(1 << 63)
_INT64_MAX = (1 << 63) - 1


# --------------------------------------------------------------------------------------------
# modes
# --------------------------------------------------------------------------------------------


def _mode_key(s: str) -> str:
    """Normalise a mode spelling: case, '_' vs '-', an optional 'round-' prefix."""
    key = s.strip().lower().replace("_", "-").replace(" ", "-")
    return key.removeprefix("round-")


class Round(StrEnum):
    """Rounding modes (names as LabVIEW, mapping to HLS ``ap_q_mode``).

    A ``str`` enum (StrEnum = str + Enum): ``str(Round.HALF_EVEN) == 'half-even'``.
    """

    #: floor toward −∞ (drop the fraction bits of the two's complement value), AP_TRN
    TRUNCATE = "truncate"
    #: nearest, ties toward +∞, AP_RND
    HALF_UP = "half-up"
    #: nearest, ties to even (LabVIEW's default), AP_RND_CONV
    HALF_EVEN = "half-even"

    @property
    def ap(self) -> str:
        """The Xilinx ``ap_q_mode`` name."""
        return _ROUND_AP[self]

    @classmethod
    def parse(cls, s: str | Round) -> Round:
        """A mode from its name ('half-even'), enum name, 'round-…' or AP_ name; else UserError."""
        if isinstance(s, Round):
            return s
        key = _mode_key(str(s))
        for mode in cls:
            if key in (mode.value, _mode_key(mode.ap)):
                return mode
        valid = ", ".join(m.value for m in cls)
        raise UserError(f"unknown rounding mode '{s}'; use one of: {valid}")


_ROUND_AP: dict[Round, str] = {
    Round.TRUNCATE: "AP_TRN",
    Round.HALF_UP: "AP_RND",
    Round.HALF_EVEN: "AP_RND_CONV",
}


class Overflow(StrEnum):
    """Overflow modes (names as LabVIEW, mapping to HLS ``ap_o_mode``).

    A ``str`` enum (StrEnum = str + Enum): ``str(Overflow.WRAP) == 'wrap'``.
    """

    #: clamp to the nearest representable value (LabVIEW's default), AP_SAT
    SATURATE = "saturate"
    #: keep the low WL bits, two's complement, AP_WRAP
    WRAP = "wrap"

    @property
    def ap(self) -> str:
        """The Xilinx ``ap_o_mode`` name."""
        return _OVERFLOW_AP[self]

    @classmethod
    def parse(cls, s: str | Overflow) -> Overflow:
        """A mode from its name ('saturate'), enum name or AP_ name; else UserError."""
        if isinstance(s, Overflow):
            return s
        key = _mode_key(str(s))
        for mode in cls:
            if key in (mode.value, _mode_key(mode.ap)):
                return mode
        valid = ", ".join(m.value for m in cls)
        raise UserError(f"unknown overflow mode '{s}'; use one of: {valid}")


_OVERFLOW_AP: dict[Overflow, str] = {Overflow.SATURATE: "AP_SAT", Overflow.WRAP: "AP_WRAP"}


# --------------------------------------------------------------------------------------------
# the type
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FxType:
    """A LabVIEW FXP type ⟨signed, WL, IWL⟩: value = raw · 2^(IWL−WL).

    Raises ValueError when WL is outside 1..64 or IWL outside −64..128.
    """

    signed: bool
    wl: int
    iwl: int

    def __post_init__(self) -> None:
        for name in ("wl", "iwl"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise ValueError(f"{name.upper()} must be an integer, got {v!r}")
            object.__setattr__(self, name, int(v))  # numpy integers → int
        if not isinstance(self.signed, bool | np.bool_):
            raise ValueError(f"signed must be a bool, got {self.signed!r}")
        object.__setattr__(self, "signed", bool(self.signed))
        if not WL_MIN <= self.wl <= WL_MAX:
            raise ValueError(f"word length WL={self.wl} is outside {WL_MIN}..{WL_MAX}")
        if not IWL_MIN <= self.iwl <= IWL_MAX:
            raise ValueError(f"integer word length IWL={self.iwl} is outside {IWL_MIN}..{IWL_MAX}")

    @property
    def frac(self) -> int:
        """Fraction bits WL − IWL (negative when the LSB weighs more than 1)."""
        return self.wl - self.iwl

    @property
    def raw_min(self) -> int:
        """Smallest raw integer: −2^(WL−1) signed, 0 unsigned."""
        return -(1 << (self.wl - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        """Largest raw integer: 2^(WL−1)−1 signed, 2^WL−1 unsigned."""
        return (1 << (self.wl - 1)) - 1 if self.signed else (1 << self.wl) - 1

    @property
    def lsb(self) -> Fraction:
        """Weight of one raw step, 2^(IWL−WL)."""
        return Fraction(2) ** (-self.frac)

    @property
    def min_value(self) -> Fraction:
        """Smallest representable value."""
        return self.raw_min * self.lsb

    @property
    def max_value(self) -> Fraction:
        """Largest representable value."""
        return self.raw_max * self.lsb

    @property
    def fits_int64(self) -> bool:
        """Whether every raw value of the type fits a numpy int64."""
        return self.wl <= 64 if self.signed else self.wl <= 63

    def contains(self, raw: int) -> bool:
        """Whether ``raw`` is a raw integer of this type."""
        return self.raw_min <= raw <= self.raw_max

    def __str__(self) -> str:
        """LabVIEW notation, ``<±16,4>`` or ``<+16,4>``."""
        return f"<{'±' if self.signed else '+'}{self.wl},{self.iwl}>"

    def ascii(self) -> str:
        """ASCII LabVIEW notation, ``<+-16,4>`` or ``<+16,4>``."""
        return f"<{'+-' if self.signed else '+'}{self.wl},{self.iwl}>"

    def ap_type(self, rnd: Round = Round.HALF_EVEN, ovf: Overflow = Overflow.SATURATE) -> str:
        """The equivalent Xilinx type, e.g. ``ap_fixed<16,4,AP_RND_CONV,AP_SAT>``."""
        base = "ap_fixed" if self.signed else "ap_ufixed"
        return f"{base}<{self.wl},{self.iwl},{Round.parse(rnd).ap},{Overflow.parse(ovf).ap}>"

    def fxpmath_dtype(self) -> str:
        """The fxpmath dtype string (word/fraction bits), e.g. ``fxp-s16/12``."""
        return f"fxp-{'s' if self.signed else 'u'}{self.wl}/{self.frac}"


_WL = r"\s*(\d+)\s*"
_INT = r"\s*([+-]?\d+)\s*"
_TYPE_FORMS: list[tuple[re.Pattern[str], str]] = [
    # <±16,4>  <+-16,4>  <+/-16,4>  <+16,4>
    (re.compile(r"<\s*(±|\+\s*-|\+\s*/\s*-|\+)" + _WL + "," + _INT + ">"), "labview"),
    # <s,16,4>  <u,16,4>
    (re.compile(r"<\s*([su])\s*," + _WL + "," + _INT + ">", re.IGNORECASE), "labview"),
    # fixed<16,4>  ufixed<16,4>  ap_fixed<16,4>  ap_ufixed<16,4>
    (re.compile(r"(?:ap_)?(u?)fixed\s*<" + _WL + "," + _INT + ">", re.IGNORECASE), "fixed"),
    # fxp-s16/12  fxp-u16/12  (word / fraction bits)
    (re.compile(r"fxp\s*-\s*([su])\s*(\d+)\s*/" + _INT, re.IGNORECASE), "fxpmath"),
]

_ACCEPTED_FORMS = (
    "<±WL,IWL>, <+-WL,IWL>, <+WL,IWL> (unsigned), <s,WL,IWL>, <u,WL,IWL>, "
    "fixed<WL,IWL>, ufixed<WL,IWL>, ap_fixed<WL,IWL>, ap_ufixed<WL,IWL>, fxp-s<WL>/<FRAC>, "
    "fxp-u<WL>/<FRAC>"
)


def _match_type(s: str) -> tuple[bool, int, int] | None:
    """(signed, WL, IWL) of the first notation that matches all of ``s``, or None."""
    text = s.strip()
    for pattern, form in _TYPE_FORMS:
        m = pattern.fullmatch(text)
        if m is None:
            continue
        tag, a, b = m.group(1), int(m.group(2)), int(m.group(3))
        if form == "labview":
            return tag.lower() != "u" and tag != "+", a, b
        if form == "fixed":
            return tag == "", a, b
        return tag.lower() == "s", a, a - b  # fxpmath: b is the fraction bits
    return None


def parse_type(s: str) -> FxType:
    """A type from any notation of docs/reference.md; UserError naming ``s`` and the accepted
    forms."""
    parsed = _match_type(s) if isinstance(s, str) else None
    if parsed is None:
        raise UserError(f"cannot parse fixed-point type '{s}'; accepted forms: {_ACCEPTED_FORMS}")
    try:
        return FxType(*parsed)
    except ValueError as exc:
        raise UserError(
            f"fixed-point type '{s}': {exc} (need WL {WL_MIN}..{WL_MAX}, IWL {IWL_MIN}..{IWL_MAX})"
        ) from None


# --------------------------------------------------------------------------------------------
# exact scalar quantization (Python ints)
# --------------------------------------------------------------------------------------------


def _round_shift(raw: int, shift: int, rnd: Round) -> int:
    """raw / 2^shift rounded to an integer by ``rnd`` (shift ≥ 1)."""
    q = raw >> shift  # floor
    if rnd is Round.TRUNCATE:
        return q
    rem = raw - (q << shift)  # 0 ≤ rem < 2^shift
    half = 1 << (shift - 1)
    if rem > half or (rem == half and (rnd is Round.HALF_UP or q & 1)):
        q += 1
    return q


def _round_div(num: int, den: int, rnd: Round) -> int:
    """num / den rounded to an integer by ``rnd`` (den ≥ 1)."""
    q, rem = divmod(num, den)  # floor, 0 ≤ rem < den
    if rnd is Round.TRUNCATE:
        return q
    twice = 2 * rem
    if twice > den or (twice == den and (rnd is Round.HALF_UP or q & 1)):
        q += 1
    return q


def _fit(q: int, t: FxType, ovf: Overflow) -> tuple[int, bool]:
    """Fit an integer at ``t``'s LSB to t's word length by ``ovf``; (raw, overflowed)."""
    lo, hi = t.raw_min, t.raw_max
    if lo <= q <= hi:
        return q, False
    if ovf is Overflow.SATURATE:
        return (hi if q > hi else lo), True
    low = q & ((1 << t.wl) - 1)
    if t.signed and low >> (t.wl - 1):
        low -= 1 << t.wl
    return low, True


def requantize(raw: int, frac_in: int, t: FxType, rnd: Round, ovf: Overflow) -> tuple[int, bool]:
    """Quantize the exact value raw · 2^−frac_in to type ``t``.

    Rounds to t.frac fraction bits by ``rnd`` (a left shift when frac_in ≤ t.frac, exact), then
    fits to t.wl bits by ``ovf``. Returns (raw integer of t, whether it saturated or wrapped).
    """
    raw = operator.index(raw)  # refuses floats: quantization never goes through float
    shift = frac_in - t.frac
    q = _round_shift(raw, shift, rnd) if shift > 0 else raw << -shift
    return _fit(q, t, ovf)


def quantize_fraction(value: Fraction, t: FxType, rnd: Round, ovf: Overflow) -> tuple[int, bool]:
    """Quantize an exact rational to type ``t``; (raw integer of t, overflowed)."""
    scaled = Fraction(value) * (Fraction(2) ** t.frac)
    q = _round_div(scaled.numerator, scaled.denominator, rnd)
    return _fit(q, t, ovf)


# --------------------------------------------------------------------------------------------
# vectorized quantization
# --------------------------------------------------------------------------------------------


def int64_path(frac_in: int, t: FxType) -> bool:
    """Whether :func:`requantize_array` computes an int64 input in int64 (else Python ints).

    The int64 path needs a target whose raw values fit int64 and a right shift of at most 63
    bits. Rounding uses floor-shift plus a remainder test (no bias addition, so no overflow);
    left shifts decide overflow by comparing the input against the shifted-down limits before
    shifting, and wrap in uint64 arithmetic, so any left shift is exact.
    """
    return t.fits_int64 and frac_in - t.frac <= 63


def _clamp64(v: int) -> int:
    return max(_INT64_MIN, min(_INT64_MAX, v))


def _round_shift_i64(raw: np.ndarray, shift: int, rnd: Round) -> np.ndarray:
    """Vectorized :func:`_round_shift` for int64, 1 ≤ shift ≤ 63."""
    q = raw >> np.int64(shift)
    if rnd is Round.TRUNCATE:
        return q
    rem = raw.view(np.uint64) & np.uint64((1 << shift) - 1)
    half = np.uint64(1 << (shift - 1))
    up = rem > half
    if rnd is Round.HALF_UP:
        up |= rem == half
    else:
        up |= (rem == half) & ((q & 1) == 1)
    return q + up.astype(np.int64)  # q ≤ 2^62 − 1, cannot overflow


def _wrap_u64(u: np.ndarray, t: FxType) -> np.ndarray:
    """Low t.wl bits of a uint64 word as t's raw integers (int64)."""
    if t.wl < 64:
        u = u & np.uint64((1 << t.wl) - 1)
    if t.signed and t.wl < 64:
        sign = np.uint64(1 << (t.wl - 1))
        return (u ^ sign).astype(np.int64) - np.int64(1 << (t.wl - 1))
    return u.view(np.int64)


def _requantize_i64(
    raw: np.ndarray, frac_in: int, t: FxType, rnd: Round, ovf: Overflow
) -> tuple[np.ndarray, np.ndarray]:
    """int64 path of :func:`requantize_array` (the caller checked :func:`int64_path`)."""
    shift = frac_in - t.frac
    lo, hi = t.raw_min, t.raw_max
    if shift > 0:
        q = _round_shift_i64(raw, shift, rnd)
        over = (q > np.int64(hi)) | (q < np.int64(lo))
        if ovf is Overflow.SATURATE:
            return np.clip(q, lo, hi).astype(np.int64), over
        return np.where(over, _wrap_u64(q.view(np.uint64), t), q), over
    left = -shift
    # raw << left > hi  ⇔  raw > floor(hi / 2^left);  raw << left < lo  ⇔  raw < ceil(lo / 2^left)
    above = raw > np.int64(_clamp64(hi >> left))
    below = raw < np.int64(_clamp64(-((-lo) >> left)))
    over = above | below
    u = raw.view(np.uint64)
    shifted = u << np.uint64(left) if left < 64 else np.zeros_like(u)  # exact mod 2^64
    if ovf is Overflow.WRAP:
        return _wrap_u64(shifted, t), over
    q = shifted.view(np.int64)  # exact where not over
    q = np.where(above, np.int64(hi), np.where(below, np.int64(lo), q))
    return q, over


def _requantize_obj(
    raw: np.ndarray, frac_in: int, t: FxType, rnd: Round, ovf: Overflow
) -> tuple[np.ndarray, np.ndarray]:
    """Exact Python-int path of :func:`requantize_array`."""
    flat = raw.ravel()
    out = np.empty(flat.shape, dtype=np.int64 if t.fits_int64 else object)
    over = np.empty(flat.shape, dtype=bool)
    for i, r in enumerate(flat.tolist()):
        out[i], over[i] = requantize(r, frac_in, t, rnd, ovf)
    return out.reshape(raw.shape), over.reshape(raw.shape)


def requantize_array(
    raw: np.ndarray, frac_in: int, t: FxType, rnd: Round, ovf: Overflow
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorized (:func:`requantize`), exact for every input.

    ``raw`` is an integer or object (Python int) array of exact values raw · 2^−frac_in.
    int64 input is computed in int64 when :func:`int64_path` allows, otherwise element by element
    with Python ints. Returns (raw array of t: int64 when t fits int64, else object; bool
    overflow array), both of ``raw``'s shape.
    """
    arr = np.asarray(raw)
    if arr.dtype.kind == "i" or (arr.dtype.kind == "u" and arr.dtype.itemsize < 8):
        arr = arr.astype(np.int64, copy=False)
    elif arr.dtype.kind == "u" or arr.dtype.kind == "O":
        arr = arr.astype(object, copy=False)
    else:
        raise TypeError(f"requantize_array needs an integer or object array, got {arr.dtype}")
    if arr.dtype == np.int64 and int64_path(frac_in, t):
        return _requantize_i64(arr, frac_in, t, rnd, ovf)
    return _requantize_obj(arr, frac_in, t, rnd, ovf)


# --------------------------------------------------------------------------------------------
# exact conversions to and from text
# --------------------------------------------------------------------------------------------

_DECIMAL = re.compile(r"[+-]?(\d+)?(\.\d*)?([eE][+-]?\d+)?")
_PREFIXED = re.compile(r"[+-]?0(?:[xX][0-9a-fA-F]+|[bB][01]+|[oO][0-7]+)")
_RATIONAL = re.compile(r"[+-]?\d+\s*/\s*\d+")
_MAX_EXPONENT = 10_000  # beyond this a decimal exponent is surely a mistake


def parse_decimal(s: str) -> Fraction:
    """An exact rational from a decimal string, never through float.

    Accepts decimals ('-0.5', '.25', '3.'), scientific ('1e-3', '2.5E+4'), prefixed integers
    ('0x1F', '-0b101', '0o17') and ratios ('1/3'). UserError on anything else or non-finite.
    """
    text = s.strip() if isinstance(s, str) else ""
    low = text.lower().lstrip("+-")
    if low in ("inf", "infinity", "nan"):
        raise UserError(f"value '{s}' is not finite; give a finite decimal number")
    try:
        if _PREFIXED.fullmatch(text):
            return Fraction(int(text, 0))
        if _RATIONAL.fullmatch(text):
            return Fraction(text.replace(" ", ""))
        m = _DECIMAL.fullmatch(text)
        if m and (m.group(1) or (m.group(2) or "") not in ("", ".")):
            if m.group(3) and abs(int(m.group(3)[1:])) > _MAX_EXPONENT:
                raise UserError(
                    f"value '{s}': decimal exponent beyond ±{_MAX_EXPONENT}; give a plausible value"
                )
            return Fraction(text)
    except (ValueError, ZeroDivisionError):
        pass
    raise UserError(
        f"cannot parse value '{s}'; give a decimal number like -0.5, 3.0625, 1e-3, 0x1F or 1/3"
    )


def to_fraction(raw: int, t: FxType) -> Fraction:
    """The exact value raw · 2^(IWL−WL) represented by a raw integer of ``t``."""
    return operator.index(raw) * t.lsb


def fraction_to_str(x: Fraction) -> str:
    """Exact decimal string of a rational, no exponent ('-0.5', '12'); 'p/q' if not terminating."""
    x = Fraction(x)
    den = x.denominator
    twos = (den & -den).bit_length() - 1
    rest = den >> twos
    fives = 0
    while rest % 5 == 0:
        rest //= 5
        fives += 1
    if rest != 1:
        return f"{x.numerator}/{den}"
    digits = max(twos, fives)  # x = n / (2^a 5^b) = n · 2^(d−a) 5^(d−b) / 10^d
    scaled = abs(x.numerator) * 2 ** (digits - twos) * 5 ** (digits - fives)
    sign = "-" if x < 0 else ""
    if digits == 0:
        return f"{sign}{scaled}"
    body = str(scaled).rjust(digits + 1, "0")
    return f"{sign}{body[:-digits]}.{body[-digits:]}"


def to_decimal_str(raw: int, t: FxType) -> str:
    """Exact decimal string of the value of a raw integer of ``t``, e.g. '-0.5', '3.0625', '12'."""
    return fraction_to_str(to_fraction(raw, t))


def hex_word(raw: int, t: FxType) -> str:
    """Two's complement WL-bit word of ``raw`` in ceil(WL/4) lower-case hex digits, no prefix."""
    raw = operator.index(raw)
    if not t.contains(raw):
        raise ValueError(f"raw value {raw} is outside the range of {t}")
    return format(raw & ((1 << t.wl) - 1), f"0{math.ceil(t.wl / 4)}x")
