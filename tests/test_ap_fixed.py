"""fxtype's quantization against Xilinx ap_fixed, integer by integer (SPEC §5, §7).

One C++ program, compiled once per module against the ap_types headers, reads cases
``<index> <hex>``: the input is an exact value given as the 320-bit two's complement raw word of
an ``ap_fixed<320,160>`` (160 fraction bits, set through ``.range()``, so no float is involved);
``index`` picks one (target type, AP_Q, AP_O) instantiation. The program casts the input to the
target type and prints the target's raw bits and whether the cast saturated or wrapped (the
cast result differs from the same rounding into a type wide enough never to overflow).
"""

from __future__ import annotations

import random
import subprocess
from collections.abc import Callable, Iterator
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from fxp_bilateral.fixedpoint.fxtype import (
    FxType,
    Overflow,
    Round,
    quantize_fraction,
    requantize,
    requantize_array,
)

IN_W, IN_I = 320, 160
IN_FRAC = IN_W - IN_I
#: extra integer bits of the never-overflowing reference type (its IWL ≥ −64 + 230 > IN_I)
WIDE_EXTRA = 230

#: (WL, IWL) of the target types, each tested signed and unsigned: WL = 1 and 64,
#: IWL negative, zero, inside, equal to WL and larger than WL, up to both IWL limits
SHAPES: list[tuple[int, int]] = [
    (1, 1), (1, -3), (1, 5), (2, 0), (5, 0), (8, 4), (8, -3), (8, 12), (16, 16), (24, 30),
    (33, -10), (40, 128), (63, 20), (64, 32), (64, -64), (64, 128), (12, -64),
]  # fmt: skip
TYPES: list[FxType] = [FxType(s, w, i) for w, i in SHAPES for s in (True, False)]
MODES: list[tuple[Round, Overflow]] = [(r, o) for r in Round for o in Overflow]

Case = tuple[int, FxType, Round, Overflow, int]  # (program index, type, rnd, ovf, input raw)


def cpp_type(t: FxType, q: str, o: str, extra: int = 0, signed: bool | None = None) -> str:
    """The C++ spelling of ``t`` (widened by ``extra`` integer bits) with AP modes q, o."""
    s = t.signed if signed is None else signed
    return f"{'ap_fixed' if s else 'ap_ufixed'}<{t.wl + extra},{t.iwl + extra},{q},{o}>"


#: the instantiations are split over this many translation units, compiled in parallel
PARTS = 2

COMMON_H = f"""\
#include <ap_fixed.h>
#include <iostream>
#include <string>

typedef ap_fixed<{IN_W}, {IN_I}> In;

template <class T, class Wide, int W>
void run(const In& x) {{
  T y = x;     // the cast under test: round by T's AP_Q, then fit by T's AP_O
  Wide w = x;  // same rounding, never overflows
  bool ovf = ((Wide)y) != w;
  std::cout << y.range(W - 1, 0).to_uint64() << ' ' << (ovf ? 1 : 0) << '\\n';
}}
"""


def program_sources() -> dict[str, str]:
    """The C++ program: one ``run<>`` instantiation per (type, rounding, overflow), spread
    over PARTS files ``part<k>.cpp`` (each a ``dispatch<k>(index, x)``), and ``main.cpp``."""
    parts: list[list[str]] = [[] for _ in range(PARTS)]
    for ti, t in enumerate(TYPES):
        for mi, (rnd, ovf) in enumerate(MODES):
            target = cpp_type(t, rnd.ap, ovf.ap)
            wide = cpp_type(t, rnd.ap, "AP_WRAP", WIDE_EXTRA, signed=True)
            idx = ti * len(MODES) + mi
            parts[idx % PARTS].append(
                f"    case {idx}: run<{target}, {wide}, {t.wl}>(x); return true;"
            )
    files = {"common.h": COMMON_H}
    for k, cases in enumerate(parts):
        body = "\n".join(cases)
        files[f"part{k}.cpp"] = (
            f'#include "common.h"\nbool dispatch{k}(int idx, const In& x) {{\n'
            f"  switch (idx) {{\n{body}\n    default: return false;\n  }}\n}}\n"
        )
    decls = "".join(f"bool dispatch{k}(int idx, const In& x);\n" for k in range(PARTS))
    calls = " || ".join(f"dispatch{k}(idx, x)" for k in range(PARTS))
    files["main.cpp"] = f"""\
#include "common.h"
{decls}
int main() {{
  std::ios::sync_with_stdio(false);
  int idx;
  std::string hex;
  while (std::cin >> idx >> hex) {{
    ap_uint<{IN_W}> bits(hex.c_str(), 16);
    In x;
    x.range({IN_W - 1}, 0) = bits;
    if (!({calls})) {{
      std::cerr << "bad index " << idx << '\\n';
      return 1;
    }}
  }}
  return 0;
}}
"""
    return files


def compile_program(gxx: str, ap_types: Path, tmp: Path) -> Path:
    """Compile the program's translation units in parallel and link it; the executable."""
    for name, text in program_sources().items():
        (tmp / name).write_text(text)
    units = sorted(tmp.glob("*.cpp"))
    flags = ["-std=c++14", "-O0", "-w", f"-I{ap_types}"]
    procs = [
        subprocess.Popen(
            [gxx, *flags, "-c", str(u), "-o", str(u.with_suffix(".o"))],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for u in units
    ]
    for u, proc in zip(units, procs, strict=True):
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"g++ failed on {u.name}:\n{err[-4000:]}"
    exe = tmp / "cast"
    link = [gxx, *(str(u.with_suffix(".o")) for u in units), "-o", str(exe)]
    done = subprocess.run(link, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"link failed:\n{done.stderr[-4000:]}"
    return exe


@pytest.fixture(scope="module")
def ap_fixed_oracle(
    tmp_path_factory: pytest.TempPathFactory,
) -> Callable[[str, Path], list[tuple[int, bool]]]:
    """ap_fixed's results for CASES; the program is compiled and run once per module.

    Module-scoped, while the ``gxx`` / ``ap_types`` fixtures (skip locally, fail in CI) are
    function-scoped: the tests pass their values in, the first call builds and runs.
    """
    cache: dict[tuple[str, Path], list[tuple[int, bool]]] = {}

    def results(gxx: str, ap_types: Path) -> list[tuple[int, bool]]:
        key = (gxx, ap_types)
        if key not in cache:
            exe = compile_program(gxx, ap_types, tmp_path_factory.mktemp("ap_fixed"))
            cache[key] = run_program(exe, CASES)
        return cache[key]

    return results


def interesting_values(t: FxType, rng: random.Random) -> Iterator[Fraction]:
    """Exact values around ``t``: on the grid, ties (±k+½ LSB), near-ties, both range ends,
    far outside, and random values with all 160 fraction bits."""
    lsb = t.lsb
    tiny = Fraction(1, 1 << IN_FRAC)
    ks = set(range(-3, 4))
    ks |= {t.raw_min + d for d in range(-3, 4)} | {t.raw_max + d for d in range(-3, 4)}
    ks |= {2 * t.raw_min - 1, 2 * t.raw_max + 1, -t.raw_max - 1, -2 * t.raw_max}
    ks |= {rng.randint(4 * t.raw_min - 4, 4 * t.raw_max + 4) for _ in range(12)}
    offsets = [Fraction(0), Fraction(1, 2), Fraction(1, 4), Fraction(3, 4)]
    for k in sorted(ks):
        for off in offsets:
            yield (k + off) * lsb
        yield (k + Fraction(1, 2)) * lsb + tiny
        yield (k + Fraction(1, 2)) * lsb - tiny
    span = (t.raw_max - t.raw_min + 1) * lsb / tiny  # the type's range in input LSBs
    assert span.denominator == 1
    for _ in range(30):
        yield rng.randint(-2 * span.numerator, 2 * span.numerator) * tiny
    for e in (130, 140, 150, 158):
        yield Fraction(rng.choice((-1, 1)) * rng.randint(1 << (e - 1), (1 << e) - 1))


def make_cases() -> list[Case]:
    """Every (type, mode) with its values, as input raws at IN_FRAC fraction bits."""
    rng = random.Random(20240521)
    cases: list[Case] = []
    limit = 1 << (IN_W - 1)
    for ti, t in enumerate(TYPES):
        values = list(interesting_values(t, rng))
        for mi, (rnd, ovf) in enumerate(MODES):
            for v in values:
                scaled = v * (1 << IN_FRAC)
                assert scaled.denominator == 1 and -limit <= scaled.numerator < limit
                cases.append((ti * len(MODES) + mi, t, rnd, ovf, scaled.numerator))
    return cases


CASES = make_cases()


def run_program(exe: Path, cases: list[Case]) -> list[tuple[int, bool]]:
    """ap_fixed's (raw, overflowed) for each case, the raw sign-extended from the WL bits."""
    mask = (1 << IN_W) - 1
    text = "".join(f"{c[0]} {c[4] & mask:x}\n" for c in cases)
    out = subprocess.run(
        [str(exe)], input=text, capture_output=True, text=True, check=True, timeout=120
    ).stdout.split("\n")
    got = []
    for (_, t, _, _, _), line in zip(cases, out, strict=False):
        bits_s, ovf_s = line.split()
        bits = int(bits_s)
        if t.signed and bits >> (t.wl - 1):
            bits -= 1 << t.wl
        got.append((bits, ovf_s == "1"))
    assert len(got) == len(cases), "the program stopped early"
    return got


def mismatches(
    cases: list[Case], expected: list[tuple[int, bool]], got: list[tuple[int, bool]]
) -> list[str]:
    """One line per case where ours differs from ap_fixed."""
    bad = []
    for (_, t, rnd, ovf, raw), exp, ap in zip(cases, expected, got, strict=True):
        if exp != ap:
            value = Fraction(raw, 1 << IN_FRAC)
            bad.append(f"{t.ap_type(rnd, ovf)} <- {value}: ours {exp}, ap_fixed {ap}")
    return bad


@pytest.fixture
def ap_results(
    ap_fixed_oracle: Callable[[str, Path], list[tuple[int, bool]]], gxx: str, ap_types: Path
) -> list[tuple[int, bool]]:
    """ap_fixed's (raw, overflowed) for every case of CASES."""
    return ap_fixed_oracle(gxx, ap_types)


def test_cases_cover_every_type_and_mode() -> None:
    assert {(c[1], c[2], c[3]) for c in CASES} == {(t, r, o) for t in TYPES for r, o in MODES}
    assert len(CASES) > 20_000


def test_requantize_matches_ap_fixed(ap_results: list[tuple[int, bool]]) -> None:
    expected = [requantize(raw, IN_FRAC, t, r, o) for _, t, r, o, raw in CASES]
    bad = mismatches(CASES, expected, ap_results)
    assert not bad, f"{len(bad)} mismatches, first: " + "\n".join(bad[:10])


def test_quantize_fraction_matches_ap_fixed(ap_results: list[tuple[int, bool]]) -> None:
    expected = [
        quantize_fraction(Fraction(raw, 1 << IN_FRAC), t, r, o) for _, t, r, o, raw in CASES
    ]
    bad = mismatches(CASES, expected, ap_results)
    assert not bad, f"{len(bad)} mismatches, first: " + "\n".join(bad[:10])


def test_requantize_array_matches_ap_fixed(ap_results: list[tuple[int, bool]]) -> None:
    """The object-array path (inputs up to 320 bits) against ap_fixed, one (type, mode) at once."""
    groups: dict[int, list[int]] = {}
    for i, c in enumerate(CASES):
        groups.setdefault(c[0], []).append(i)
    expected: list[tuple[int, bool]] = [(0, False)] * len(CASES)
    for idxs in groups.values():
        _, t, r, o, _ = CASES[idxs[0]]
        raws = np.array([CASES[i][4] for i in idxs], dtype=object)
        out, over = requantize_array(raws, IN_FRAC, t, r, o)
        for i, q, f in zip(idxs, out.tolist(), over.tolist(), strict=True):
            expected[i] = (int(q), bool(f))
    bad = mismatches(CASES, expected, ap_results)
    assert not bad, f"{len(bad)} mismatches, first: " + "\n".join(bad[:10])


def test_checker_detects_a_corrupted_expectation(ap_results: list[tuple[int, bool]]) -> None:
    expected = [requantize(raw, IN_FRAC, t, r, o) for _, t, r, o, raw in CASES]
    assert not mismatches(CASES, expected, ap_results)
    i = len(CASES) // 3
    raw, flag = expected[i]
    expected[i] = (raw ^ 1, flag)
    bad = mismatches(CASES, expected, ap_results)
    assert len(bad) == 1 and f"ours ({raw ^ 1}, {flag})" in bad[0]
    expected[i] = (raw, not flag)
    assert len(mismatches(CASES, expected, ap_results)) == 1
