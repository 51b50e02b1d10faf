"""Small shared helpers for the tests (not fixtures)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fxp_bilateral.engines.sim import open_loop
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.registry import target
from fxp_bilateral.targets.vectors import VectorSet, render, sets_from_runs, write_vectors
from fxp_bilateral.targets.verify import required_tools, run_set, write_target


def stress_codes(n: int = 3000, seed: int = 1) -> np.ndarray:
    """Random walks, full-scale jumps and holds at the rails: (n, 2) int32 ADC codes."""
    rs = np.random.default_rng(seed)
    codes = np.cumsum(rs.integers(-3, 4, size=(n, 2)), axis=0)
    q = n // 10
    codes[3 * q: 4 * q] = 32767
    codes[4 * q: 5 * q, 0] = -32768
    codes[5 * q: 5 * q + 50] = rs.integers(-32768, 32768, size=(50, 2))
    return np.clip(codes, -32768, 32767).astype(np.int32)


#: a narrow design whose truncate/wrap/half-up nodes overflow on the stress set
NARROW: dict[str, Any] = {
    "default": {"wl": 14, "const_wl": 12, "round": "truncate", "overflow": "wrap",
                "margin_bits": 0},
    "groups": {"observer": {"wl": 20, "round": "half-up"}},
    "nodes": {"u_c": {"type": "<±10,-2>", "overflow": "saturate"},
              "dac_s": {"round": "half-up"}}}

#: a design with exact intermediates wider than 64 bits (79)
WIDE: dict[str, Any] = {"default": {"wl": 40, "const_wl": 40},
                        "nodes": {"u_c": {"wl": 16, "overflow": "wrap"}}}


def write_stress_vectors(pipe: Pipeline, out: Path) -> None:
    """The stress set alone (open loop) as a vector folder of the pipeline's design."""
    d = pipe.design
    write_vectors(out, render(pipe.cfg, d, pipe.float_model,
                              sets_from_runs(pipe.cfg, d, [], stress=True, directed=False)))


def corrupt(vs: VectorSet, k: int, flag: bool) -> str:
    """The vector text with one expected output code (or the flag word) changed at step k."""
    lines = vs.text().splitlines(keepends=True)
    f = lines[k].split()
    if flag:  # the last field
        f[-1] = format(int(f[-1], 16) ^ 1, "x")
    else:  # the first output code, after the input codes
        n_in = vs.codes.shape[1]
        f[n_in] = str(int(f[n_in]) + 1)
    lines[k] = " ".join(f) + "\n"
    return "".join(lines)


def open_loop_set(pipe: Pipeline, name: str, codes: np.ndarray) -> VectorSet:
    """The design's open-loop outputs and flags on ``codes`` as a vector set."""
    run = codes.astype(np.int32) if pipe.netlist.fits_int64 else codes.astype(np.int64)
    out, oc, of, _ = open_loop(pipe.design, [run])
    return VectorSet(name, "stress", codes, out[0], of[0], oc[0])


def check_every_testbench(pipe: Pipeline, names: list[str], vs: VectorSet, tmp: Path,
                          bad_out: int, bad_flag: int) -> None:
    """Every testbench of each target passes ``vs`` and fails it with the output code at step
    ``bad_out`` or the flag word at step ``bad_flag`` corrupted."""
    good, out_f, flag_f = (tmp / f for f in ("good.txt", "bad_out.txt", "bad_flag.txt"))
    good.write_text(vs.text())
    out_f.write_text(corrupt(vs, bad_out, flag=False))
    flag_f.write_text(corrupt(vs, bad_flag, flag=True))
    tools = required_tools(names)
    for name in names:
        src = tmp / name
        write_target(pipe, name, src)
        for tb in target(name).testbenches():
            work = tmp / f"build-{name}-{tb.name}"
            work.mkdir()
            cmd = tb.build(src, work, tools)
            ok = run_set(cmd, tb, name, vs.name, good, vs.steps, None)
            assert ok.passed, f"{name}/{tb.name}: {ok.message}"
            for bad in (out_f, flag_f):
                r = run_set(cmd, tb, name, vs.name, bad, vs.steps, None)
                assert not r.passed and "FAIL" in r.message, f"{name}/{tb.name}: {r.message}"
