"""The batch as the inner loop: one generated step for a block of designs, measured against
the engine's batch (the batch as the outer loop) — the other layout the compiled kernels
could take (engines/kernel.py).

The default graph's cells are generated as straight-line code, each cell a loop over the
designs of the batch on a design-minor layout (V[slot, b], the steps in T[j, col, b]) with
the quantization written without branches (shift right, then left; range check as a mask;
saturate and wrap both computed, one selected), so that LLVM may vectorise the loop over
designs. It first checks its DAC codes and overflow counts against the engine's, integer by
integer, then prints the two rates. A measurement, not an engine: the graphs it covers are
the default's primitives (products, sums, negations, comparisons and selects of its clamps,
primed registers); a clamp's saturation report is not counted.

Usage::

    python bench/batch_inner.py [--designs 1000] [--steps 20000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench import batch_codes, batch_designs  # noqa: E402
from fxp_bilateral.controllers import build_graph  # noqa: E402
from fxp_bilateral.engines import sim  # noqa: E402
from fxp_bilateral.engines.vm import PCode, PCol, PIns  # noqa: E402
from fxp_bilateral.load import load_config  # noqa: E402
from fxp_bilateral.pipeline import Pipeline  # noqa: E402

I64_MIN, I64_MAX = -(1 << 63), (1 << 63) - 1
#: the design-minor step columns: shifts, bias, odd-bit mask, right and left shift, range,
#: the wrap flag and mask
SA, SB, SC, BIAS, ODD, R, L, LO, HI, WRAP, MASK = range(11)


def inner_tables(T: np.ndarray) -> np.ndarray:
    """(B, rows, N_PCOLS) program tables as (rows, 11, B) branch-free columns."""
    B, rows, _ = T.shape
    out = np.zeros((rows, 11, B), dtype=np.int64)
    sh = T[:, :, PCol.SH]
    out[:, SA] = T[:, :, PCol.SA].T
    out[:, SB] = T[:, :, PCol.SB].T
    out[:, SC] = T[:, :, PCol.SC].T
    out[:, BIAS] = np.where(sh > 0, T[:, :, PCol.BIAS], 0).T
    out[:, ODD] = np.where(sh > 0, T[:, :, PCol.ODD], 0).T
    out[:, R] = np.maximum(sh, 0).T
    out[:, L] = np.maximum(-sh, 0).T
    check = T[:, :, PCol.CHECK] != 0
    out[:, LO] = np.where(check, T[:, :, PCol.LO], I64_MIN).T
    out[:, HI] = np.where(check, T[:, :, PCol.HI], I64_MAX).T
    out[:, WRAP] = np.where(check, T[:, :, PCol.WRAP], 0).T
    out[:, MASK] = np.where(check, T[:, :, PCol.HI] - T[:, :, PCol.LO], -1).T
    return out


_CMP = {PCode.LT: "<", PCode.GT: ">", PCode.LE: "<=", PCode.GE: ">="}


def source(prog: sim.Program, ins: np.ndarray) -> str:
    """The generated open loop over a batch of the fixed-point program ``ins``, the designs
    innermost."""
    body: list[str] = []
    for r in ins:
        op, d, a, b, c, j, fl, q = (int(r[i]) for i in (PIns.OP, PIns.DST, PIns.A, PIns.B,
                                                        PIns.C, PIns.ROW, PIns.FLAG, PIns.Q))
        if op == PCode.PRIME:
            body += ["if k == 0:", "    for q in range(nb):", f"        V[{d}, q] = V[{a}, q]"]
            continue
        if op == PCode.REPORT:  # actuator saturation: not counted in this measurement
            continue
        x, y = f"(V[{a}, q] << TT[{j}, {SA}, q])", f"(V[{b}, q] << TT[{j}, {SB}, q])"
        z = f"(V[{c}, q] << TT[{j}, {SC}, q])"
        expr = {PCode.MUL: f"{x} * {y}", PCode.ADD: f"{x} + {y}", PCode.SUB: f"{x} - {y}",
                PCode.NEG: f"-{x}", PCode.SELECT: f"{y} if V[{a}, q] != 0 else {z}",
                PCode.OR: f"1 if (V[{a}, q] != 0) | ({y} != 0) else 0",
                **{k: f"1 if {x} {v} {y} else 0" for k, v in _CMP.items()}}
        if op not in expr:
            raise ValueError(f"opcode {PCode(op).name}: not in this measurement")
        body += ["for q in range(nb):", f"    t = {expr[op]}"]
        if not q:
            body.append(f"    V[{d}, q] = t")
            continue
        body += [f"    t = t + TT[{j}, {BIAS}, q] + ((t >> TT[{j}, {R}, q]) & TT[{j}, {ODD}, q])",
                 f"    t = (t >> TT[{j}, {R}, q]) << TT[{j}, {L}, q]",
                 f"    lo = TT[{j}, {LO}, q]", f"    hi = TT[{j}, {HI}, q]",
                 "    over = 1 if (t > hi) | (t < lo) else 0"]
        if fl >= 0:
            body += [f"    OC[{fl}, q] += over",
                     f"    OF[{fl}, q] = k if (over == 1) & (OF[{fl}, q] < 0) else OF[{fl}, q]"]
        body += ["    s = hi if t > hi else (lo if t < lo else t)",
                 f"    w = ((t - lo) & TT[{j}, {MASK}, q]) + lo",
                 f"    V[{d}, q] = (w if TT[{j}, {WRAP}, q] != 0 else s) if over == 1 else t"]
    io = [int(s) for s in prog.io]
    upd = [f"        V[{int(d)}, q] = V[{int(s)}, q]" for d, s in prog.updates]
    lines = ["def run(V, TT, CODES, OUT, OC, OF):", "    nb = V.shape[1]",
             "    for k in range(CODES.shape[1]):", "        for q in range(nb):",
             f"            V[{io[0]}, q] = CODES[q, k, 0]",
             f"            V[{io[1]}, q] = CODES[q, k, 1]"]
    lines += ["        " + x for x in body]
    lines += ["        for q in range(nb):", f"            OUT[q, k, 0] = V[{io[2]}, q]",
              f"            OUT[q, k, 1] = V[{io[3]}, q]"]
    lines += ["        for q in range(nb):"] + ["    " + u for u in upd]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args(argv)
    cfg = load_config(None)
    pipe = Pipeline(cfg)
    graph = build_graph(cfg.params)
    codes = pipe.float_runs([cfg.params.scenario("soft")])[0].codes
    assert codes is not None
    designs = batch_designs(graph, pipe.float_ranges, args.designs)
    cl = batch_codes(codes, args.designs, args.steps)
    models = [sim.as_model(d) for d in designs]
    prog = sim._program(graph)
    ctl = sim._ctl(models, prog, True)
    ns: dict[str, object] = {}
    low = sim._lowered(models)
    assert low is not None
    exec(source(prog, low.instructions), ns)  # noqa: S102
    run = numba.njit(error_model="numpy", nogil=True)(ns["run"])
    B, N = args.designs, args.steps
    CODES = np.stack(cl).astype(np.int64)
    TT = inner_tables(ctl.T)
    nq = len(graph.quantized)

    def inner(threads: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The batch split into ``threads`` blocks of designs, one thread each."""
        from concurrent.futures import ThreadPoolExecutor

        V = np.ascontiguousarray(ctl.V0.T.copy())
        OUT = np.zeros((B, N, 2), dtype=np.int64)
        OC = np.zeros((nq, B), dtype=np.int64)
        OF = np.full((nq, B), -1, dtype=np.int64)
        cuts = np.linspace(0, B, threads + 1).astype(int)
        blocks = [(np.ascontiguousarray(V[:, a:b]), np.ascontiguousarray(TT[:, :, a:b]),
                   CODES[a:b], np.zeros((b - a, N, 2), dtype=np.int64),
                   np.zeros((nq, b - a), dtype=np.int64), np.full((nq, b - a), -1, np.int64))
                  for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
        with ThreadPoolExecutor(max_workers=threads) as ex:
            list(ex.map(lambda blk: run(*blk), blocks))
        for (a, b), blk in zip(zip(cuts[:-1], cuts[1:], strict=True), blocks, strict=True):
            OUT[a:b], OC[:, a:b], OF[:, a:b] = blk[3], blk[4], blk[5]
        return OUT, OC, OF

    t0 = time.perf_counter()
    inner()
    t_compile = time.perf_counter() - t0
    os.environ["FXPB_KERNEL"] = "table"
    t0 = time.perf_counter()
    outs, oc, of, _ = sim.open_loop_batch(designs, cl)
    t_outer = time.perf_counter() - t0
    ok = True
    print(f"engine (table interpreter, batch outer, {os.cpu_count()} threads): "
          f"{B * N / t_outer:.3e} config-steps/s")
    for threads in sorted({1, os.cpu_count() or 1}):
        t0 = time.perf_counter()
        OUT, OC, OF = inner(threads)
        t_inner = time.perf_counter() - t0
        same = (all(np.array_equal(OUT[b], outs[b]) for b in range(B))
                and np.array_equal(OC.T, oc) and np.array_equal(OF.T, of))
        ok = ok and same
        print(f"batch inner, branch-free, {threads} thread(s): {B * N / t_inner:.3e} "
              f"config-steps/s, bit-exact to the engine: {same}")
    print(f"batch of {B} designs x {N} steps; the batch-inner step's compile: "
          f"{t_compile:.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
