"""The compiled kernels (engines/kernel.py), one more spelling of the netlist's primitive steps:
the graph and the design kernel reproduce the committed golden vectors of the default design
integer by integer (DAC codes and sticky flags, every set), the design kernel equals the table
interpreter on 4ch, smc_fc and the closed loop, both equal the reference on a wide design,
and a kernel generated with a planted off-by-one rounding bias fails the vectors. The fuzzer
runs the kernels as another target (tests/test_fuzz.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fxp_bilateral.engines import kernel as kmod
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
    runs = [Run(pipe.cfg.params, sc, pipe.design)]
    monkeypatch.setenv("FXPB_KERNEL", "table")
    (a,) = simulate(runs)
    monkeypatch.setenv("FXPB_KERNEL", "design")
    (b,) = simulate(runs)
    assert a.codes is not None and b.codes is not None and a.dac is not None
    assert np.array_equal(a.codes, b.codes) and np.array_equal(a.dac, b.dac)
    assert a.stats == b.stats and np.array_equal(a.overflow_counts, b.overflow_counts)


def test_a_planted_off_by_one_rounding_fails_the_vectors(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every half-up or half-even bias one too large: the vectors see it."""
    d = Pipeline().design
    codes, dac, _ = vector_set("stress")
    true_quantize = kmod._Fixed.quantize

    def planted(self: kmod._Fixed, r: np.ndarray, j: int) -> list[str]:
        return [ln.replace("t = t + ", "t = t + 1 + ", 1) for ln in true_quantize(self, r, j)]

    monkeypatch.setattr(kmod._Fixed, "quantize", planted)
    out, _, _ = run_kind(monkeypatch, "design", d, [codes])
    assert not np.array_equal(out[0].astype(np.int64), dac)


def test_the_kernels_are_straight_line_and_cached(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from fxp_bilateral.engines.sim import _program

    d = Pipeline().design
    prog = _program(d.graph)
    src = kmod.step_sources(prog)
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
