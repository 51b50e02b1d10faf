"""Property tests of fixedpoint.fxtype / quantize against an independent oracle (SPEC §5).

The oracle below works on exact rationals: it divides by powers of two as Fractions, rounds with
math.floor / the built-in round() (which rounds Fractions half to even), and fits with a modulo
formula; the implementation instead shifts integers, tests remainders and masks bits.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest
from fxpmath import Fxp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fxp_bilateral.errors import UserError
from fxp_bilateral.fixedpoint.calculator import quantize_value
from fxp_bilateral.fixedpoint.fxtype import (
    FxType,
    Overflow,
    Round,
    fraction_to_str,
    hex_word,
    int64_path,
    parse_decimal,
    parse_type,
    quantize_fraction,
    requantize,
    requantize_array,
    to_decimal_str,
    to_fraction,
)

INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1

#: deterministic in CI: derandomized, no deadline (big-int examples vary in time).
#: FAST tests cost well under 1 ms an example, SLOW ones a few ms; the two files stay < 60 s.
FAST = settings(
    max_examples=300,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
MANY = settings(FAST, max_examples=1500)
SLOW = settings(FAST, max_examples=150)


# --------------------------------------------------------------------------------------------
# the oracle: exact rationals, written independently of the implementation
# --------------------------------------------------------------------------------------------


def oracle_limits(t: FxType) -> tuple[int, int]:
    """(lowest, highest) raw integer, from the definition of a WL-bit two's complement word."""
    if t.signed:
        return -(2 ** (t.wl - 1)), 2 ** (t.wl - 1) - 1
    return 0, 2**t.wl - 1


def oracle_round(x: Fraction, rnd: Round) -> int:
    """x rounded to an integer: floor, nearest-ties-up, nearest-ties-even."""
    if rnd is Round.TRUNCATE:
        return math.floor(x)
    if rnd is Round.HALF_UP:
        return math.floor(x + Fraction(1, 2))
    return round(x)  # Fraction.__round__ with no digits rounds half to even


def oracle_quantize(x: Fraction, t: FxType, rnd: Round, ovf: Overflow) -> tuple[int, bool]:
    """Quantize the exact value x to t: divide by the LSB, round, then saturate or wrap."""
    lsb = Fraction(2) ** t.iwl / Fraction(2) ** t.wl
    n = oracle_round(x / lsb, rnd)
    lo, hi = oracle_limits(t)
    if lo <= n <= hi:
        return n, False
    if ovf is Overflow.SATURATE:
        return min(max(n, lo), hi), True
    return lo + (n - lo) % 2**t.wl, True


def oracle_requantize(
    raw: int, frac_in: int, t: FxType, rnd: Round, ovf: Overflow
) -> tuple[int, bool]:
    return oracle_quantize(Fraction(raw) / Fraction(2) ** frac_in, t, rnd, ovf)


# --------------------------------------------------------------------------------------------
# strategies
# --------------------------------------------------------------------------------------------

#: word lengths with the int64 / uint64 edges (WL 63, 64) and WL 1 drawn often
word_lengths = st.one_of(st.integers(1, 64), st.sampled_from([1, 2, 31, 32, 33, 62, 63, 64]))
types = st.builds(
    FxType,
    st.booleans(),
    word_lengths,
    st.one_of(st.integers(-64, 128), st.sampled_from([-64, -1, 0, 1, 64, 127, 128])),
)
rounds = st.sampled_from(list(Round))
overflows = st.sampled_from(list(Overflow))


@st.composite
def target_int(draw: st.DrawFn, t: FxType) -> int:
    """An integer at t's LSB: near 0, near either range end, inside, just or far outside."""
    lo, hi = oracle_limits(t)
    anchor = draw(st.sampled_from(["zero", "min", "max", "inside", "outside", "far"]))
    if anchor == "zero":
        k = 0
    elif anchor == "min":
        k = lo
    elif anchor == "max":
        k = hi
    elif anchor == "inside":
        k = draw(st.integers(lo, hi))
    elif anchor == "outside":
        k = draw(st.integers(2 * lo - 2**t.wl, 2 * hi + 2**t.wl))
    else:
        k = draw(st.integers(-(2**200), 2**200))
    return k + draw(st.integers(-3, 3))


@st.composite
def raw_for(draw: st.DrawFn, t: FxType, shift: int) -> int:
    """An input raw at t.frac + shift fraction bits around a target integer: exact grid points,
    exact ties (±k + ½ LSB, also negative), one input LSB either side of a tie, random."""
    k = draw(target_int(t))
    if shift <= 0:
        return k >> -shift  # k / 2^|shift| floored: the input grid is coarser than t's
    half = 2 ** (shift - 1)
    sub = draw(
        st.one_of(
            st.sampled_from([0, half, half - 1, half + 1, 2**shift - 1]),
            st.integers(0, 2**shift - 1),
        )
    )
    return k * 2**shift + sub


@st.composite
def scalar_cases(draw: st.DrawFn) -> tuple[int, int, FxType, Round, Overflow]:
    t = draw(types)
    shift = draw(st.one_of(st.integers(-3, 3), st.integers(-8, 8), st.integers(-80, 80)))
    raw = draw(raw_for(t, shift))
    return raw, t.frac + shift, t, draw(rounds), draw(overflows)


@st.composite
def array_cases(draw: st.DrawFn, int64: bool) -> tuple[list[int], int, FxType, Round, Overflow]:
    """One (type, frac_in, modes) and a list of raws; int64=True: raws and shift in the
    int64 path's domain (raws clamped into int64, which adds the int64 extremes)."""
    t = draw(types.filter(lambda t: t.fits_int64) if int64 else types)
    edges = st.sampled_from([-64, -63, -62, -1, 0, 1, 2, 62, 63])
    shift = draw(st.one_of(st.integers(-3, 3), edges, st.integers(-70, 63 if int64 else 80)))
    raws = draw(st.lists(raw_for(t, shift), min_size=1, max_size=24))
    if int64:
        raws = [min(max(r, INT64_MIN), INT64_MAX) for r in raws]
        raws += draw(st.lists(st.sampled_from([INT64_MIN, INT64_MAX, -1, 0, 1]), max_size=3))
    return raws, t.frac + shift, t, draw(rounds), draw(overflows)


# --------------------------------------------------------------------------------------------
# requantize / quantize_fraction / requantize_array against the oracle
# --------------------------------------------------------------------------------------------


@MANY
@given(scalar_cases())
def test_requantize_matches_oracle(case: tuple[int, int, FxType, Round, Overflow]) -> None:
    raw, frac_in, t, rnd, ovf = case
    got = requantize(raw, frac_in, t, rnd, ovf)
    assert got == oracle_requantize(raw, frac_in, t, rnd, ovf)
    assert type(got[0]) is int and t.raw_min <= got[0] <= t.raw_max


@MANY
@given(
    types,
    rounds,
    overflows,
    st.integers(-(2**70), 2**70),
    st.one_of(st.integers(1, 12), st.integers(1, 2**70)),
    st.integers(-8, 8),
)
def test_quantize_fraction_matches_oracle(
    t: FxType, rnd: Round, ovf: Overflow, num: int, den: int, exp2: int
) -> None:
    """Rationals of any denominator (non-dyadic too): num/den · 2^exp2 LSB of t."""
    x = Fraction(num, den) * Fraction(2) ** (exp2 - t.frac)
    assert quantize_fraction(x, t, rnd, ovf) == oracle_quantize(x, t, rnd, ovf)


@MANY
@given(scalar_cases())
def test_quantize_fraction_agrees_with_requantize_on_dyadics(
    case: tuple[int, int, FxType, Round, Overflow],
) -> None:
    raw, frac_in, t, rnd, ovf = case
    x = Fraction(raw, 1) / Fraction(2) ** frac_in
    assert quantize_fraction(x, t, rnd, ovf) == oracle_quantize(x, t, rnd, ovf)


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        # <±8,4>, LSB 1/16: ties in both directions, both ends, past both ends
        (Fraction(33, 32), {"truncate": 16, "half-up": 17, "half-even": 16}),
        (Fraction(35, 32), {"truncate": 17, "half-up": 18, "half-even": 18}),
        (Fraction(-33, 32), {"truncate": -17, "half-up": -16, "half-even": -16}),
        (Fraction(-35, 32), {"truncate": -18, "half-up": -17, "half-even": -18}),
        (Fraction(-1, 32), {"truncate": -1, "half-up": 0, "half-even": 0}),
        (Fraction(255, 32), {"truncate": 127, "half-up": 127, "half-even": 127}),
        (Fraction(-257, 32), {"truncate": -128, "half-up": -128, "half-even": -128}),
    ],
)
def test_hand_checked_ties(value: Fraction, expected: dict[str, int]) -> None:
    t = FxType(True, 8, 4)
    for name, raw in expected.items():
        assert quantize_fraction(value, t, Round(name), Overflow.SATURATE)[0] == raw


def test_hand_checked_overflow() -> None:
    s8 = FxType(True, 8, 8)
    assert requantize(128, 0, s8, Round.TRUNCATE, Overflow.SATURATE) == (127, True)
    assert requantize(128, 0, s8, Round.TRUNCATE, Overflow.WRAP) == (-128, True)
    assert requantize(-129, 0, s8, Round.TRUNCATE, Overflow.WRAP) == (127, True)
    assert requantize(255, 1, s8, Round.HALF_UP, Overflow.SATURATE) == (127, True)  # 127.5→128
    assert requantize(255, 1, s8, Round.HALF_UP, Overflow.WRAP) == (-128, True)
    assert requantize(255, 1, s8, Round.TRUNCATE, Overflow.WRAP) == (127, False)
    u4 = FxType(False, 4, 4)
    assert requantize(-1, 0, u4, Round.TRUNCATE, Overflow.SATURATE) == (0, True)
    assert requantize(-1, 0, u4, Round.TRUNCATE, Overflow.WRAP) == (15, True)
    assert requantize(-1, 2, u4, Round.HALF_EVEN, Overflow.SATURATE) == (0, False)  # −¼ → 0
    assert requantize(3, -2, FxType(True, 4, 6), Round.TRUNCATE, Overflow.WRAP) == (3, False)
    assert requantize(1, 0, FxType(True, 1, 1), Round.TRUNCATE, Overflow.WRAP) == (-1, True)


def test_requantize_refuses_floats() -> None:
    with pytest.raises(TypeError):
        requantize(1.5, 0, FxType(True, 8, 4), Round.TRUNCATE, Overflow.SATURATE)  # type: ignore[arg-type]


def _check_array(
    raws: list[int], frac_in: int, t: FxType, rnd: Round, ovf: Overflow, arr: np.ndarray
) -> None:
    out, over = requantize_array(arr, frac_in, t, rnd, ovf)
    assert out.shape == arr.shape and over.shape == arr.shape and over.dtype == bool
    assert out.dtype == (np.int64 if t.fits_int64 else object)
    expected = [oracle_requantize(r, frac_in, t, rnd, ovf) for r in raws]
    assert [int(v) for v in out.ravel().tolist()] == [e[0] for e in expected]
    assert over.ravel().tolist() == [e[1] for e in expected]


@settings(FAST, max_examples=600)
@given(array_cases(int64=True))
def test_requantize_array_int64_path(case: tuple[list[int], int, FxType, Round, Overflow]) -> None:
    raws, frac_in, t, rnd, ovf = case
    assert int64_path(frac_in, t)
    _check_array(raws, frac_in, t, rnd, ovf, np.array(raws, dtype=np.int64))


def _edge_raws(t: FxType, shift: int) -> list[int]:
    """int64 raws at the int64 extremes and at / around both range ends of t and its ties."""
    raws = {INT64_MIN, INT64_MIN + 1, -1, 0, 1, INT64_MAX - 1, INT64_MAX}
    for k in (t.raw_min, t.raw_max, 0):
        for d in (-2, -1, 0, 1, 2):
            if shift > 0:
                base = (k + d) * 2**shift
                raws |= {base, base + 2 ** (shift - 1), base + 2 ** (shift - 1) - 1}
            else:
                raws.add((k + d) >> -shift)
    return sorted(min(max(r, INT64_MIN), INT64_MAX) for r in raws)


@pytest.mark.parametrize("wl", [1, 2, 62, 63, 64])
@pytest.mark.parametrize("signed", [True, False])
def test_requantize_array_int64_edges(wl: int, signed: bool) -> None:
    """Every mode and the shifts at the int64 path's edges, on the int64 extremes."""
    for iwl in (-64, 0, wl, 128):
        t = FxType(signed, wl, iwl)
        for shift in (-64, -63, -62, -2, -1, 0, 1, 2, 62, 63):
            raws = _edge_raws(t, shift)
            arr = np.array(raws, dtype=np.int64)
            assert int64_path(t.frac + shift, t) == t.fits_int64
            for rnd in Round:
                for ovf in Overflow:
                    _check_array(raws, t.frac + shift, t, rnd, ovf, arr)


@SLOW
@given(array_cases(int64=False))
def test_requantize_array_object_path(
    case: tuple[list[int], int, FxType, Round, Overflow],
) -> None:
    raws, frac_in, t, rnd, ovf = case
    arr = np.empty(len(raws), dtype=object)
    arr[:] = raws
    _check_array(raws, frac_in, t, rnd, ovf, arr)


@SLOW
@given(
    types,
    st.integers(64, 140),
    rounds,
    overflows,
    st.lists(st.integers(INT64_MIN, INT64_MAX), min_size=1, max_size=10),
)
def test_requantize_array_int64_input_fallback(
    t: FxType, shift: int, rnd: Round, ovf: Overflow, raws: list[int]
) -> None:
    """int64 input where int64 arithmetic would not do (shift > 63, or unsigned WL 64)."""
    frac_in = t.frac + shift
    assert not int64_path(frac_in, t)
    _check_array(raws, frac_in, t, rnd, ovf, np.array(raws, dtype=np.int64))
    u64 = FxType(False, 64, 0)
    assert not int64_path(0, u64)
    _check_array(raws, 0, u64, rnd, ovf, np.array(raws, dtype=np.int64))


def test_requantize_array_shapes_and_dtypes() -> None:
    t = FxType(True, 8, 4)
    raw = np.arange(-600, 600, dtype=np.int16).reshape(4, 3, 100)
    out, over = requantize_array(raw, 6, t, Round.HALF_EVEN, Overflow.WRAP)
    assert out.shape == raw.shape and out.dtype == np.int64
    flat = [oracle_requantize(int(r), 6, t, Round.HALF_EVEN, Overflow.WRAP) for r in raw.ravel()]
    assert out.ravel().tolist() == [f[0] for f in flat]
    assert over.ravel().tolist() == [f[1] for f in flat]
    big = np.array([2**64 - 1, 2**63, 5], dtype=np.uint64)
    out, over = requantize_array(big, 0, FxType(False, 64, 64), Round.TRUNCATE, Overflow.WRAP)
    assert out.dtype == object and out.tolist() == [2**64 - 1, 2**63, 5]
    assert not over.any()
    with pytest.raises(TypeError):
        requantize_array(np.array([1.0]), 0, t, Round.TRUNCATE, Overflow.WRAP)


# --------------------------------------------------------------------------------------------
# fxpmath cross-check
# --------------------------------------------------------------------------------------------
# Found by experiment (fxpmath 0.4.10), for float inputs that are exact in float64:
#   fxpmath rounding='floor'  == our truncate (floor toward −∞, AP_TRN)
#   fxpmath rounding='around' == our half-even (it uses numpy.around: ties to even, AP_RND_CONV),
#                                not ties-away-from-zero
#   fxpmath overflow='saturate' == our saturate, overflow='wrap' == our wrap, with either rounding
#   (fxpmath rounds first, then fits, as we do).
# No fxpmath mode equals half-up (ties toward +∞); its 'trunc' and 'fix' round toward zero and
# 'ceil' is the ceiling, so those differ from all of ours (test_fxpmath_trunc_is_not_floor).
# fxpmath computes through float64, so the cross-check keeps WL ≤ 40 and |raw| < 2^53 with
# power-of-two scalings that stay in float64's normal range: every input is then exact.
# Another trap found here: an input array holding any |value| ≥ 2^64 sends fxpmath 0.4.10 down an
# object-dtype path that skips rounding for the whole array (1.5 LSB → 1 with 'around'; it warns
# "Object dtype reached rounding ..."), so the inputs also stay below 2^63 in magnitude.

FXPMATH_ROUND = {Round.TRUNCATE: "floor", Round.HALF_EVEN: "around"}
FXPMATH_OVERFLOW = {Overflow.SATURATE: "saturate", Overflow.WRAP: "wrap"}


@st.composite
def fxpmath_cases(draw: st.DrawFn) -> tuple[list[int], int, FxType, Round, Overflow]:
    t = FxType(draw(st.booleans()), draw(st.integers(1, 40)), draw(st.integers(-24, 64)))
    shift = draw(st.integers(-6, 12))
    raws = draw(st.lists(raw_for(t, shift), min_size=1, max_size=20))
    frac_in = t.frac + shift
    limit = min(Fraction(2**53), Fraction(2) ** (63 + frac_in))
    raws = [r for r in raws if abs(r) < limit] or [0]
    rnd = draw(st.sampled_from(list(FXPMATH_ROUND)))
    return raws, frac_in, t, rnd, draw(overflows)


@FAST
@given(fxpmath_cases())
def test_fxpmath_agrees_where_semantics_coincide(
    case: tuple[list[int], int, FxType, Round, Overflow],
) -> None:
    raws, frac_in, t, rnd, ovf = case
    floats = [float(Fraction(r) / Fraction(2) ** frac_in) for r in raws]
    assert [Fraction(f) for f in floats] == [Fraction(r) / Fraction(2) ** frac_in for r in raws]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = Fxp(
            np.array(floats),
            signed=t.signed,
            n_word=t.wl,
            n_frac=t.frac,
            rounding=FXPMATH_ROUND[rnd],
            overflow=FXPMATH_OVERFLOW[ovf],
        )
    theirs = [int(v) for v in np.atleast_1d(x.val).tolist()]
    ours, _ = requantize_array(np.array(raws, dtype=np.int64), frac_in, t, rnd, ovf)
    assert ours.tolist() == theirs


def test_fxpmath_trunc_is_not_floor() -> None:
    """The SPEC §5 trap: fxpmath's default 'trunc' rounds −0.5 LSB toward zero, ours floors."""
    x = Fxp(-0.5, signed=True, n_word=8, n_frac=0, rounding="trunc")
    assert int(x.val) == 0
    assert requantize(-1, 1, FxType(True, 8, 8), Round.TRUNCATE, Overflow.SATURATE)[0] == -1


@FAST
@given(types)
def test_fxpmath_reads_our_dtype(t: FxType) -> None:
    x = Fxp(None, dtype=t.fxpmath_dtype())
    assert (x.signed, x.n_word, x.n_frac) == (t.signed, t.wl, t.frac)


# --------------------------------------------------------------------------------------------
# types: properties, parsing and printing
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("t", "raw_min", "raw_max", "lsb"),
    [
        (FxType(True, 16, 4), -32768, 32767, Fraction(1, 4096)),
        (FxType(False, 8, -2), 0, 255, Fraction(1, 1024)),
        (FxType(True, 4, 8), -8, 7, Fraction(16)),
        (FxType(True, 1, 1), -1, 0, Fraction(1)),
        (FxType(False, 64, 128), 0, 18446744073709551615, Fraction(2**64)),
        (FxType(True, 64, -64), -(2**63), 2**63 - 1, Fraction(1, 2**128)),
    ],
)
def test_type_properties(t: FxType, raw_min: int, raw_max: int, lsb: Fraction) -> None:
    assert (t.raw_min, t.raw_max, t.lsb) == (raw_min, raw_max, lsb)
    assert (t.min_value, t.max_value) == (raw_min * lsb, raw_max * lsb)
    assert t.frac == t.wl - t.iwl


@pytest.mark.parametrize(
    ("signed", "wl", "iwl"),
    [(True, 0, 0), (True, 65, 4), (False, 16, 129), (True, 16, -65), (True, 16.0, 4)],
)
def test_type_limits(signed: bool, wl: int, iwl: int) -> None:
    with pytest.raises(ValueError, match="WL|integer"):
        FxType(signed, wl, iwl)


def test_printing() -> None:
    s, u = FxType(True, 16, 4), FxType(False, 16, 4)
    assert (str(s), s.ascii(), str(u), u.ascii()) == ("<±16,4>", "<+-16,4>", "<+16,4>", "<+16,4>")
    assert s.ap_type(Round.HALF_EVEN, Overflow.SATURATE) == "ap_fixed<16,4,AP_RND_CONV,AP_SAT>"
    assert u.ap_type(Round.TRUNCATE, Overflow.WRAP) == "ap_ufixed<16,4,AP_TRN,AP_WRAP>"
    assert FxType(True, 8, 8).ap_type(Round.HALF_UP, Overflow.WRAP) == (
        "ap_fixed<8,8,AP_RND,AP_WRAP>"
    )
    assert (s.fxpmath_dtype(), u.fxpmath_dtype()) == ("fxp-s16/12", "fxp-u16/12")
    assert FxType(True, 8, 12).fxpmath_dtype() == "fxp-s8/-4"


def _spaced(draw: Callable[[st.SearchStrategy[str]], str], text: str) -> str:
    """``text`` with random blanks around its punctuation."""
    out = []
    for ch in text:
        if ch in "<>,/":
            out.append(
                draw(st.sampled_from(["", " ", "  "])) + ch + draw(st.sampled_from(["", " "]))
            )
        else:
            out.append(ch)
    return draw(st.sampled_from(["", " "])) + "".join(out) + draw(st.sampled_from(["", "\t"]))


@SLOW
@given(types, st.data())
def test_parse_print_round_trip(t: FxType, data: st.DataObject) -> None:
    sign = "s" if t.signed else "u"
    forms = [
        str(t),
        t.ascii(),
        f"<{sign},{t.wl},{t.iwl}>",
        f"<{sign.upper()},{t.wl},{t.iwl}>",
        f"{'' if t.signed else 'u'}fixed<{t.wl},{t.iwl}>",
        f"ap_{'' if t.signed else 'u'}fixed<{t.wl},{t.iwl}>",
        t.fxpmath_dtype(),
        f"fxp-{sign}{t.wl}/{t.wl - t.iwl}",
    ]
    if t.signed:
        forms += [f"<+/-{t.wl},{t.iwl}>", f"<±{t.wl},{t.iwl}>"]
    else:
        forms += [f"<+{t.wl},{t.iwl}>"]
    for form in forms:
        assert parse_type(form) == t, form
        assert parse_type(_spaced(data.draw, form)) == t, form
    assert str(parse_type(t.ascii())) == str(t)


@pytest.mark.parametrize(
    "bad",
    [
        "", "16,4", "<16,4>", "<±16>", "<±16,4", "±16,4>", "<±0,4>", "<±65,4>", "<±16,129>",
        "<±16,-65>", "<x,16,4>", "<s16,4>", "<±16.5,4>", "<++16,4>", "<±-16,4>", "fixed<16>",
        "fixed<65,4>", "ap_fixed<16,4,AP_RND,AP_SAT>", "sfixed<16,4>", "int16", "fxp-s16",
        "fxp-x16/4", "fxp-s16/-113", "fxp-s16/81", "fxp-s0/0", "fxp-s16/4-complex", "<±16,4>x",
    ],
)  # fmt: skip
def test_parse_type_rejects(bad: str) -> None:
    with pytest.raises(UserError) as info:
        parse_type(bad)
    msg = str(info.value)
    assert "\n" not in msg and f"'{bad}'" in msg
    assert ("accepted forms" in msg) or ("IWL" in msg and "WL" in msg)


def test_mode_parsing() -> None:
    assert Round.parse("half-even") is Round.HALF_EVEN
    assert Round.parse("HALF_UP") is Round.HALF_UP
    assert Round.parse("round-half-up") is Round.HALF_UP
    assert Round.parse(" AP_TRN ") is Round.TRUNCATE
    assert Round.parse("ap_rnd_conv") is Round.HALF_EVEN
    assert Overflow.parse("AP_WRAP") is Overflow.WRAP and Overflow.parse("Saturate").ap == "AP_SAT"
    assert [r.ap for r in Round] == ["AP_TRN", "AP_RND", "AP_RND_CONV"]
    assert str(Round.HALF_EVEN) == "half-even" and isinstance(Overflow.WRAP, str)
    for parse, bad, names in [
        (Round.parse, "nearest", "truncate, half-up, half-even"),
        (Round.parse, "trunc", "truncate, half-up, half-even"),
        (Overflow.parse, "clip", "saturate, wrap"),
    ]:
        with pytest.raises(UserError, match=re.escape(names)):
            parse(bad)


# --------------------------------------------------------------------------------------------
# exact text conversions
# --------------------------------------------------------------------------------------------


def decimal_oracle(raw: int, t: FxType) -> str:
    """The represented value printed by the decimal module (exact at 400 digits)."""
    with localcontext() as ctx:
        ctx.prec = 400
        d = Decimal(raw) * Decimal(2) ** (-t.frac)
        text = format(d.normalize(), "f")
    return "0" if text in ("0", "-0") else text


@FAST
@given(types, st.data())
def test_to_decimal_str_is_exact(t: FxType, data: st.DataObject) -> None:
    raw = data.draw(st.integers(t.raw_min, t.raw_max))
    text = to_decimal_str(raw, t)
    assert text == decimal_oracle(raw, t)
    assert re.fullmatch(r"-?\d+(\.\d*[1-9])?", text)
    assert Fraction(text) == to_fraction(raw, t) == Fraction(raw) * Fraction(2) ** t.iwl / 2**t.wl


def test_to_decimal_str_examples() -> None:
    s84 = FxType(True, 8, 4)
    assert [to_decimal_str(r, s84) for r in (-8, 49, 0, -128, 127)] == [
        "-0.5", "3.0625", "0", "-8", "7.9375",
    ]  # fmt: skip
    assert to_decimal_str(3, FxType(False, 4, 6)) == "12"
    assert to_decimal_str(1, FxType(True, 64, -64)) == decimal_oracle(1, FxType(True, 64, -64))
    assert (
        fraction_to_str(Fraction(1, 3)) == "1/3" and fraction_to_str(Fraction(-3, 40)) == "-0.075"
    )


@FAST
@given(types, st.data())
def test_hex_word(t: FxType, data: st.DataObject) -> None:
    raw = data.draw(st.integers(t.raw_min, t.raw_max))
    text = hex_word(raw, t)
    assert len(text) == -(-t.wl // 4) and re.fullmatch(r"[0-9a-f]+", text)
    assert int(text, 16) == raw % 2**t.wl


def test_hex_word_examples() -> None:
    assert hex_word(-1, FxType(True, 8, 4)) == "ff"
    assert hex_word(-1, FxType(True, 5, 1)) == "1f"
    assert hex_word(5, FxType(True, 5, 1)) == "05"
    assert hex_word(-(2**63), FxType(True, 64, 0)) == "8000000000000000"
    assert hex_word(1, FxType(False, 1, 1)) == "1"
    with pytest.raises(ValueError):
        hex_word(128, FxType(True, 8, 4))


@FAST
@given(
    st.integers(-(10**30), 10**30),
    st.integers(-60, 60),
    st.sampled_from(["e", "E"]),
    st.sampled_from(["", "+"]),
)
def test_parse_decimal_scientific(mantissa: int, exp10: int, e: str, plus: str) -> None:
    text = f"{plus if mantissa >= 0 else ''}{mantissa}{e}{exp10}"
    assert parse_decimal(text) == mantissa * Fraction(10) ** exp10


@FAST
@given(st.integers(-(10**20), 10**20), st.text("0123456789", min_size=1, max_size=25))
def test_parse_decimal_fixed_notation(whole: int, digits: str) -> None:
    sign = "-" if whole < 0 else ""
    text = f" {sign}{abs(whole)}.{digits} "
    expected = abs(whole) + Fraction(int(digits), 10 ** len(digits))
    assert parse_decimal(text) == (-expected if whole < 0 else expected)


def test_parse_decimal_examples() -> None:
    assert parse_decimal("-0.5") == Fraction(-1, 2)
    assert parse_decimal("1e-3") == Fraction(1, 1000)
    assert parse_decimal(".25") == Fraction(1, 4) and parse_decimal("3.") == 3
    assert parse_decimal("0x1F") == 31 and parse_decimal("-0b101") == -5
    assert parse_decimal("1/3") == Fraction(1, 3)
    assert parse_decimal("0.1") == Fraction(1, 10)  # exact, unlike float 0.1


@pytest.mark.parametrize(
    "bad",
    ["", " ", "abc", "1.2.3", "1e", "e5", "--1", "0x", "1/0", "nan", "inf", "-Infinity", "1e99999",
     ".", "1,5", "0x1G", "1 2"],
)  # fmt: skip
def test_parse_decimal_rejects(bad: str) -> None:
    with pytest.raises(UserError) as info:
        parse_decimal(bad)
    assert "\n" not in str(info.value) and f"'{bad}'" in str(info.value)


# --------------------------------------------------------------------------------------------
# the quantize command's API
# --------------------------------------------------------------------------------------------


def test_quantize_value_defaults_are_labview() -> None:
    r = quantize_value("1.03125", "<±8,4>")  # 16.5 LSB: a tie, half-even → 16
    assert (r.round, r.overflow_mode) == (Round.HALF_EVEN, Overflow.SATURATE)
    assert (r.raw, r.hex, r.value, r.overflow, r.error) == (16, "10", "1", False, "-0.03125")
    j = r.to_json()
    assert {k: j[k] for k in ("raw", "hex", "value", "overflow", "type", "round")} == {
        "raw": 16, "hex": "0x10", "value": "1", "overflow": False, "type": "<±8,4>",
        "round": "half-even",
    }  # fmt: skip
    assert (j["overflow_mode"], j["error"]) == ("saturate", "-0.03125")


def test_quantize_value_modes_and_overflow() -> None:
    r = quantize_value("-9", "fxp-s8/4", rnd="truncate", ovf="wrap")  # −144 LSB wraps to 112
    assert (r.raw, r.hex, r.value, r.overflow, r.error) == (112, "70", "7", True, "16")
    r = quantize_value("100", "<+8,4>", ovf="saturate")
    assert (r.raw, r.value, r.overflow) == (255, "15.9375", True)
    r = quantize_value("-0.03125", "<±8,4>", rnd="half-up")
    assert (r.raw, r.value) == (0, "0")
    text = r.to_text()
    assert "raw" in text and "<±8,4>" in text and len(text.splitlines()) >= 5


@FAST
@given(types, rounds, overflows, st.integers(-(10**40), 10**40), st.integers(-60, 20))
def test_quantize_value_error_is_exact(
    t: FxType, rnd: Round, ovf: Overflow, mantissa: int, exp10: int
) -> None:
    text = f"{mantissa}e{exp10}"
    r = quantize_value(text, t.ascii(), rnd.value, ovf.value)
    x = mantissa * Fraction(10) ** exp10
    assert (r.raw, r.overflow) == oracle_quantize(x, t, rnd, ovf)
    assert Fraction(r.error) == Fraction(r.value) - x == r.raw * t.lsb - x


@pytest.mark.parametrize(
    ("value", "type_str", "rnd", "ovf", "what"),
    [
        ("abc", "<±8,4>", "half-even", "saturate", "'abc'"),
        ("nan", "<±8,4>", "half-even", "saturate", "'nan'"),
        ("1", "<±99,4>", "half-even", "saturate", "'<±99,4>'"),
        ("1", "int8", "half-even", "saturate", "'int8'"),
        ("1", "<±8,4>", "nearest", "saturate", "'nearest'"),
        ("1", "<±8,4>", "half-even", "clip", "'clip'"),
    ],
)
def test_quantize_value_bad_input(value: str, type_str: str, rnd: str, ovf: str, what: str) -> None:
    with pytest.raises(UserError, match=re.escape(what)):
        quantize_value(value, type_str, rnd, ovf)
