"""The compiled kernels (engines/kernel.py), one more spelling of the netlist's primitive steps:
the graph and the design kernel reproduce the committed golden vectors of the default design
integer by integer (DAC codes and sticky flags, every set), the design kernel equals the table
interpreter on 4ch, smc_fc and the closed loop, both equal the reference on a wide design,
and a kernel generated with a planted off-by-one rounding bias fails the vectors. The
double-word primitives (engines/wide.py) equal Python integers; the compiled double-word
design kernel equals the Python-integer interpreter on smc and smc_fc designs with 79–80-bit
intermediates, open and closed loop, and fails with a planted off-by-one. The fuzzer runs the
kernels as another target (tests/test_fuzz.py)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fxp_bilateral.engines import kernel as kmod
from fxp_bilateral.engines.pysource import Stmt, lines
from fxp_bilateral.engines.sim import Run, open_loop, simulate
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import load_config
from fxp_bilateral.pipeline import Pipeline

from .conftest import VECTORS
from .helpers import stress_codes

ROOT = Path(__file__).resolve().parents[1]


def vector_set(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ADC codes (N, 2), expected DAC codes (N, 2) and sticky flag words (N,) of a set."""
    rows = [ln.split() for ln in (VECTORS / f"{name}.txt").read_text().splitlines()]
    codes = np.array([[int(r[0]), int(r[1])] for r in rows], dtype=np.int32)
    dac = np.array([[int(r[2]), int(r[3])] for r in rows], dtype=np.int64)
    flags = np.array([int(r[4], 16) for r in rows], dtype=object)
    return codes, dac, flags


def sticky(first: np.ndarray, n: int) -> np.ndarray:
    """The sticky flag word of every step from each flag's first overflow step."""
    out = np.zeros(n, dtype=object)
    out[:] = 0
    for j, k in enumerate(first):
        if k >= 0:
            out[int(k):] += 1 << j
    return out


def run_kind(monkeypatch: pytest.MonkeyPatch, kind: str, design: object,
             codes: list[np.ndarray]) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    monkeypatch.setenv("FXPB_KERNEL", kind)
    out, oc, of, _ = open_loop(design, codes)  # type: ignore[arg-type]
    return out, oc, of


@pytest.mark.parametrize("kind", ["graph", "design"])
def test_kernels_reproduce_the_committed_vectors(kind: str,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    d = Pipeline().design
    sets = {n: vector_set(n) for n in ("free", "soft", "hard", "stress")}
    out, _, of = run_kind(monkeypatch, kind, d, [s[0] for s in sets.values()])
    for b, (name, (_, dac, flags)) in enumerate(sets.items()):
        assert np.array_equal(out[b].astype(np.int64), dac), (kind, name)
        assert (sticky(of[b], len(dac)) == flags).all(), (kind, name)


@pytest.mark.parametrize("controller", ["4ch", "smc_fc"])
def test_the_design_kernel_equals_the_interpreter(controller: str,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    d = Pipeline(load_config(None, controller)).design
    codes = [stress_codes(4000, seed=7)]
    ref = run_kind(monkeypatch, "table", d, codes)
    got = run_kind(monkeypatch, "design", d, codes)
    assert np.array_equal(ref[0][0], got[0][0])
    assert np.array_equal(ref[1], got[1]) and np.array_equal(ref[2], got[2])


def test_closed_loop_on_the_design_kernel_equals_the_interpreter(
        monkeypatch: pytest.MonkeyPatch) -> None:
    pipe = Pipeline()
    sc = next(s for s in pipe.cfg.params.scenarios if s.name == "hard")
    same_closed_loop(monkeypatch, Run(pipe.cfg.params, sc, pipe.design), "table", "design")


def same_closed_loop(monkeypatch: pytest.MonkeyPatch, run: Run, *kinds: str) -> None:
    """The run's ADC and DAC codes, metrics and overflow counts agree on both engines."""
    res = []
    for kind in kinds:
        monkeypatch.setenv("FXPB_KERNEL", kind)
        res += simulate([run])
    a, b = res
    assert a.codes is not None and b.codes is not None and a.dac is not None
    assert np.array_equal(a.codes, b.codes) and np.array_equal(a.dac, b.dac)
    assert a.stats == b.stats and np.array_equal(a.overflow_counts, b.overflow_counts)


def test_a_planted_off_by_one_rounding_fails_the_vectors(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every half-up or half-even bias one too large: the vectors see it."""
    d = Pipeline().design
    codes, dac, _ = vector_set("stress")
    true_quantize = kmod._Fixed.quantize

    def planted(self: kmod._Fixed, r: np.ndarray, j: int) -> list[Stmt]:
        return [ln.replace("t = t + ", "t = t + 1 + ", 1)
                for ln in lines(true_quantize(self, r, j))]

    monkeypatch.setattr(kmod._Fixed, "quantize", planted)
    monkeypatch.setattr(kmod, "_design_src", {})  # not the true source memoised earlier
    out, _, _ = run_kind(monkeypatch, "design", d, [codes])
    assert not np.array_equal(out[0].astype(np.int64), dac)


def test_the_kernels_are_straight_line_and_cached(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from fxp_bilateral.engines.models import FixedController
    from fxp_bilateral.engines.sim import _program

    d = Pipeline().design
    prog = _program(d.graph)
    src = kmod.step_sources(prog, FixedController.of(d).lowered.instructions)
    assert "for i in range" not in src and "PROG[" not in src  # no dispatch loop
    assert "# v_m (add)" in src and "T[b, " in src  # the graph kind reads the steps
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("FXPB_KERNEL", "design")
    monkeypatch.setattr(kmod, "_loaded", {})
    open_loop(d, [stress_codes(600)])
    files = list((tmp_path / "fxp-bilateral" / "kernels").glob("fxpb_kernel_*.py"))
    assert len(files) == 1
    text = files[0].read_text()
    step = text[text.index("def _step_fixed"):text.index("def _step_float")]
    assert "T[b, " not in step and "V[" in step  # the design kind: every step a literal
    assert list((tmp_path / "fxp-bilateral" / "kernels" / "__pycache__").glob("*.nbi"))
    monkeypatch.setenv("FXPB_KERNEL", "fast")
    with pytest.raises(UserError, match="FXPB_KERNEL='fast': choose one of auto, table, graph"):
        open_loop(d, [stress_codes(600)])


@pytest.mark.parametrize("kind", ["graph", "design"])
def test_wide_designs_run_the_kernels_exactly(kind: str,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Intermediates above 64 bits: the kernel's source on Python integers equals the
    independent node-by-node reference."""
    import dataclasses

    from fxp_bilateral.engines.reference import fixed_run
    from fxp_bilateral.netlist.lowering import lower

    from .helpers import WIDE

    cfg = load_config(None)
    d = Pipeline(dataclasses.replace(cfg, types=WIDE, source="wide")).design
    assert not lower(d).fits_int64
    codes = stress_codes(400, seed=11).astype(np.int64)
    out, _, of = run_kind(monkeypatch, kind, d, [codes])
    ref, st = fixed_run(d, [(int(a), int(b)) for a, b in codes])
    assert np.array_equal(out[0], np.array(ref))
    first = {n.name: int(k) for n, k in zip(d.graph.quantized, of[0], strict=True) if k >= 0}
    assert first == st.overflow_first and first  # WIDE's u_c wraps


# --- double-word kernels (engines/wide.py): designs whose intermediates pass 62 bits ---------

#: shift amounts the double-word primitives are checked at (each a literal of the code)
DW_SHIFTS = (1, 31, 63, 64, 65, 100, 127)
I128 = (-(1 << 127), (1 << 127) - 1)
I64 = (-(1 << 63), (1 << 63) - 1)


def _dw_checker() -> object:
    """One numba function spelling every primitive of engines/wide.py on (a, b) and the
    int64 x, y, its results as double words (h, l) in an array."""
    import numba

    from fxp_bilateral.engines import wide as W

    body = ["ah = _U(AH)", "al = _U(AL)", "bh = _U(BH)", "bl = _U(BL)"]
    outs: list[tuple[str, str]] = []

    def emit(stmts: list[Stmt], hi: str, lo: str) -> None:
        n = len(outs)
        body.extend(lines(stmts) + [f"r{n}h = _I({hi})", f"r{n}l = _I({lo})"])
        outs.append((f"r{n}h", f"r{n}l"))

    emit(W.add("h", "l", "ah", "al", "bh", "bl"), "h", "l")
    emit(W.sub("h", "l", "ah", "al", "bh", "bl"), "h", "l")
    emit(W.neg("h", "l", "ah", "al"), "h", "l")
    emit(W.mul("h", "l", "X", "Y"), "h", "l")
    emit(W.mul("h", "l", "X", "X"), "h", "l")  # a square: one operand twice
    emit(W.mul("h", "l", "Y", "(-3)"), "h", "l")  # by a literal
    for s in DW_SHIFTS:
        emit(["h = ah", "l = al"] + W.shr("h", "l", s), "h", "l")
        emit(["h = ah", "l = al"] + W.shl("h", "l", s), "h", "l")
        emit([], W.ulit(0), W.bit("ah", "al", s))
        emit(W.load("h", "l", "X", s) if s < 64 else W.load("h", "l", "(X >> 63)", s), "h", "l")
    for op in ("<", "<=", ">", ">=", "==", "!="):
        emit([], W.ulit(0), f"(1 if {W.compare(op, 'ah', 'al', 'bh', 'bl')} else 0)")
    src = ["def dw(AH, AL, BH, BL, X, Y):", *lines(body, 1)]
    src += [f"    return np.array([{', '.join(a + ', ' + b for a, b in outs)}], dtype=np.int64)"]
    ns: dict[str, object] = {"np": np, "_U": np.uint64, "_I": np.int64}
    exec("\n".join(src), ns)  # noqa: S102
    return numba.njit(error_model="numpy")(ns["dw"])


def _dw_expected(a: int, b: int, x: int, y: int) -> list[int]:
    """The same results from Python integers, modulo 2^128 as (h, l)."""
    from fxp_bilateral.engines.wide import split

    def wrap(v: int) -> int:
        v &= (1 << 128) - 1
        return v - (1 << 128) if v >> 127 else v

    vals = [wrap(a + b), wrap(a - b), wrap(-a), x * y, x * x, -3 * y]
    for s in DW_SHIFTS:
        vals += [a >> s, wrap(a << s), (a >> s) & 1, wrap((x if s < 64 else x >> 63) << s)]
    vals += [int(a < b), int(a <= b), int(a > b), int(a >= b), int(a == b), int(a != b)]
    return [w for v in vals for w in split(v)]


_DW = None


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.integers(*I128), st.integers(*I128), st.integers(*I64), st.integers(*I64))
def test_double_word_primitives_equal_python_integers(a: int, b: int, x: int, y: int) -> None:
    """add, sub, neg, the signed 64 × 64 → 128 multiply, arithmetic shifts right and left,
    bit reads, aligned loads and the six comparisons, integer by integer; the edges (±2^127,
    ±2^63, equal operands) are among hypothesis's draws."""
    global _DW
    from fxp_bilateral.engines.wide import split

    if _DW is None:
        _DW = _dw_checker()
    got = [int(v) for v in _DW(*split(a), *split(b), x, y)]  # type: ignore[operator]
    assert got == _dw_expected(a, b, x, y)


def _wide_design(controller: str) -> object:
    import dataclasses

    from .helpers import WIDE

    cfg = load_config(None, controller)
    types = WIDE if controller == "smc" else {"default": WIDE["default"]}
    return Pipeline(dataclasses.replace(cfg, types=types, source="wide")).design


@pytest.mark.parametrize("controller", ["smc", "smc_fc"])  # smc_fc: every nonlinear cell
def test_the_double_word_kernel_equals_the_exact_interpreter(
        controller: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A design with 79–80-bit intermediates runs compiled (int64 words, double-word cells)
    and equals the Python-integer interpreter: DAC codes, overflow counts, first steps."""
    from fxp_bilateral.engines import sim
    from fxp_bilateral.netlist.lowering import lower

    d = _wide_design(controller)
    nl = lower(d)  # type: ignore[arg-type]
    assert not nl.fits_int64 and nl.max_work_bits > 64
    model = sim.as_model(d)  # type: ignore[arg-type]
    monkeypatch.setenv("FXPB_KERNEL", "design")
    assert sim._wide([model], 10) is nl
    monkeypatch.setenv("FXPB_KERNEL", "auto")  # a short batch pays no compile, a long one does
    if not kmod.cached(kmod._wide_source(sim._program(d.graph), nl)):  # type: ignore[attr-defined]
        assert sim._wide([model], 1000) is None
    assert sim._wide([model], 10**6) is nl
    codes = [stress_codes(3000, seed=5)]
    ref = run_kind(monkeypatch, "table", d, codes)  # vm.pure(): Python integers
    got = run_kind(monkeypatch, "design", d, codes)
    assert np.array_equal(ref[0][0], got[0][0])
    assert np.array_equal(ref[1], got[1]) and np.array_equal(ref[2], got[2])
    if controller == "smc":
        assert ref[1].sum() > 0  # WIDE's u_c wraps: the wrap path runs


def test_closed_loop_on_the_double_word_kernel_equals_the_exact_interpreter(
        monkeypatch: pytest.MonkeyPatch) -> None:
    d = _wide_design("smc")
    cfg = load_config(None)
    sc = dataclasses_replace_duration(next(s for s in cfg.params.scenarios
                                           if s.name == "hard"), 0.2)
    same_closed_loop(monkeypatch, Run(cfg.params, sc, d), "table", "design")  # type: ignore[arg-type]


def dataclasses_replace_duration(sc: object, seconds: float) -> object:
    """The scenario cut to its first ``seconds`` (its trajectory's leading segments)."""
    import dataclasses

    traj, t = [], 0.0
    for dur, x in sc.trajectory:  # type: ignore[attr-defined]
        traj.append((min(dur, seconds - t), x))
        t += dur
        if t >= seconds:
            break
    return dataclasses.replace(sc, trajectory=tuple(traj))  # type: ignore[type-var]


def test_a_planted_off_by_one_in_a_double_word_cell_fails(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every double-word cell's result one LSB too large (a rounding off by one): the exact
    interpreter sees it. (A bias one too large at the exact product's LSB, the int64 plant,
    changes nothing here: 38-bit shifts leave no ties in 3,000 steps.)"""
    d = _wide_design("smc")
    codes = [stress_codes(3000, seed=5)]
    ref = run_kind(monkeypatch, "table", d, codes)
    true_quantize = kmod._Wide.quantize_wide

    def planted(self: kmod._Wide, r: np.ndarray, j: int) -> list[str]:
        return [*true_quantize(self, r, j), "tl = tl + 1"]

    monkeypatch.setattr(kmod._Wide, "quantize_wide", planted)
    monkeypatch.setattr(kmod, "_wide_src", {})  # not the true source memoised earlier
    got = run_kind(monkeypatch, "design", d, codes)
    assert not np.array_equal(ref[0][0], got[0][0])


def test_auto_compiles_only_where_it_pays_or_is_cached(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """``auto``: a short batch on a cold kernel cache runs the interpreter; a batch long
    enough to pay the compile, or a design whose kernel is in the cache, runs the kernel;
    several designs weigh the graph kernel, inside a search against the search's steps; the
    float reference stays on the interpreter."""
    from fxp_bilateral.engines import sim

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(kmod, "_loaded", {})
    monkeypatch.setenv("FXPB_KERNEL", "auto")
    pipe = Pipeline()
    d = sim.as_model(pipe.design)
    prog = sim._program(d.graph)
    ctl = sim._ctl([d], prog, True)
    low = d.lowered  # type: ignore[union-attr]
    vm = kmod.kernel(prog, None, kind="table").__name__  # the table interpreter's module
    assert kmod.kernel(prog, ctl, low=low, steps=1000).__name__ == vm
    pays = int(kmod.COMPILE_S["design"] / kmod.SAVING_S["design"]) + 1
    # imported, compiled on first call
    assert kmod.kernel(prog, ctl, low=low, steps=pays).__name__ != vm
    cfg = load_config(None)
    other = sim.as_model(Pipeline(dataclasses.replace(
        cfg, types={"default": {"wl": 28, "const_wl": 18}}, source="wl28")).design)
    two = sim._ctl([d, other], prog, True)
    assert kmod.kernel(prog, two, low=low, steps=pays).__name__ == vm  # the graph kernel pays later
    with kmod.expect_graph(10**10):  # a search: its many batches pay the graph kernel
        g = kmod.kernel(prog, two, low=low, steps=1000)
        assert g.__name__ != vm
    monkeypatch.setattr(kmod, "_loaded", {})  # imported, never called: nothing compiled
    assert kmod.kernel(prog, two, low=low, steps=1000).__name__ == vm
    assert kmod.kernel(prog, None, steps=10**12).__name__ == vm  # the float reference
    monkeypatch.setattr(kmod, "_loaded", {})
    # written, never compiled: not cached
    assert kmod.kernel(prog, ctl, low=low, steps=1000).__name__ == vm
    monkeypatch.setenv("FXPB_KERNEL", "design")
    open_loop(pipe.design, [stress_codes(600)])  # compiles it into the cache
    monkeypatch.setenv("FXPB_KERNEL", "auto")
    monkeypatch.setattr(kmod, "_loaded", {})
    assert kmod.kernel(prog, ctl, low=low, steps=1000).__name__ != vm  # cached: the design kernel


def test_the_design_kernel_memo_keys_on_values_not_addresses() -> None:
    """Python-integer tables (the exact path): each design, built and dropped in turn, gets
    its own constants' source — never a freed design's whose integers had the same
    addresses (a key on object arrays' bytes did, in 48 of 50 rounds)."""
    from fxp_bilateral.engines import sim, vm

    m = sim.as_model(_wide_design("smc"))  # type: ignore[arg-type]
    prog = sim._program(m.graph)
    T64 = np.stack([m.type_table()]).astype(object)
    slot = int(prog.const_slots[0])
    low = m.lowered  # type: ignore[union-attr]
    for i in range(20):
        V = np.zeros((1, low.n_slots), dtype=object)
        V[:] = 0
        V[0, slot] = 10**9 + i  # a design differing in one constant
        ctl = vm.Ctl(V, T64.copy(), None)
        assert f"({10**9 + i})" in kmod._sources(prog, ctl, "design", low), i
        del ctl, V
