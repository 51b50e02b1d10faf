"""Benchmarks of the fxp_bilateral engines (the README's Speed section), side by side in one run.

1. ``fxpmath_ratio``: the default design's controller step written the natural fxpmath way
   (``Fxp(a op b, like=T_node)`` per operation node) against the compiled open-loop engine on
   a full 140 k-step ADC trace; also the pure-Python exact VM and the node-by-node reference.
2. ``batch_steps_per_s``: the compiled batch engine over B = 1, 10, 100, 1000 different designs.
3. ``closed_loop_fixed_over_float``: one 2.8 s scenario (soft) closed loop, fixed vs float;
   a batch of 64 float runs against 64 single runs.
4. A 21-word-length × 3-scenario closed-loop fixed sweep: ``sweep_s`` through the code path of
   the ``sweep`` command (fresh pipeline: float reference, designs, one batch, figures), and
   ``sweep_engine_s`` as one bare ``simulate`` batch.
5. ``optimize_s``: ``optimize`` (bits) on the default config (``--quick``: two nodes).
6. ``c_step_ns``: the generated C controller step, gcc -O2, timed in a loop over the soft
   scenario's ADC codes; ``hand_step_ns``: the paper's controller written by hand in C
   (double precision, bench/hand_step.c), checked against the float reference's DAC codes;
   and the HDL simulators' steps/s (Verilator, Icarus, GHDL) on the
   committed vectors, each with its build time.
7. ``compiled_step_ns``, ``closed_loop_step_ns`` (the design kernel) and per kind (table
   interpreter, graph kernel, design kernel: ``kernel_*``): the first call on a cold kernel
   cache, the controller step on one core, the closed-loop step, the sweep of 4; the profile
   (``profile_*``): the open and closed loop with an empty controller step.
8. ``first_run_s`` / ``second_run_s``: ``fxp-bilateral flow`` in a fresh process on cold
   caches (numba's and the kernels'), then warm; the engines' first use alone (not --quick).

Every compiled kernel is called once before timing (numba compiles on the first call, or loads
its on-disk cache); the warm-up time is reported separately. Inputs are deterministic (the
scenarios' fixed seeds, a fixed seed for the batch's design choice and trace offsets).

Usage::

    python bench/bench.py            # readable table
    python bench/bench.py --json     # exactly one JSON object on stdout
    python bench/bench.py --quick    # smaller sizes (smoke test, < 60 s)
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np
from fxpmath import Fxp

from fxp_bilateral.config import Config
from fxp_bilateral.controllers import build_graph
from fxp_bilateral.engines import reference, vm
from fxp_bilateral.engines.kernel import use_kernel
from fxp_bilateral.engines.sim import FloatController, Run, open_loop, open_loop_batch, simulate
from fxp_bilateral.fixedpoint.design import Design, resolve_design
from fxp_bilateral.fixedpoint.fxtype import Overflow, Round
from fxp_bilateral.load import load_config
from fxp_bilateral.model.graph import Graph, Op
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.params import Params, Scenario
from fxp_bilateral.pipeline import Pipeline

R = TypeVar("R")

#: seed of every random choice the benchmark makes (batch designs, trace offsets)
SEED = 20240607

#: targets (the README's Speed section): name → (value key, comparison, bound)
TARGETS: dict[str, tuple[str, str, float]] = {
    "fxpmath_ratio >= 2000": ("fxpmath_ratio", ">=", 2000.0),
    "batch_steps_per_s[1000] >= 5e6": ("batch_steps_per_s.1000", ">=", 5e6),
    "closed_loop_fixed_s <= 5": ("closed_loop_fixed_s", "<=", 5.0),
    "closed_loop_fixed_over_float <= 3": ("closed_loop_fixed_over_float", "<=", 3.0),
    "closed_loop_float_s <= 3": ("closed_loop_float_s", "<=", 3.0),
    "sweep_21wl_x_3sc_s <= 5 (sweep command path)": ("sweep_s", "<=", 5.0),
    "optimize_s <= 120 (default config)": ("optimize_s", "<=", 120.0),
    "c_step_ns <= 100 (gcc -O2)": ("c_step_ns", "<=", 100.0),
    # compiled kernels (the targets, 2-core machine)
    "batch_steps_per_s[1000] >= 3e7 (compiled kernels)": ("batch_steps_per_s.1000", ">=", 3e7),
    "compiled_step_ns <= 2x c_step_ns": ("compiled_over_c_step", "<=", 2.0),
    "sweep_s <= 0.7 (compiled kernels)": ("sweep_s", "<=", 0.7),
    "optimize_s <= 30 (compiled kernels)": ("optimize_s", "<=", 30.0),
    "wide_steps_per_s >= 1e6": ("wide_steps_per_s", ">=", 1e6),
    "first_run_s <= 30 (flow, cold caches)": ("first_run_s", "<=", 30.0),
}

#: the C timing loop around the generated step (codes from a file, DAC codes folded into a
#: checksum so the compiler cannot drop the calls)
C_TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fxpb_controller.h"
int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "r");
    long reps = atol(argv[2]), n = 0, k, r;
    static int32_t cm[1 << 18], cs[1 << 18];
    int32_t dm, ds;
    long acc = 0;
    fxpb_state_t s;
    struct timespec t0, t1;
    while (n < (1 << 18) && fscanf(f, "%d %d", &cm[n], &cs[n]) == 2)
        n++;
    fclose(f);
    fxpb_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (r = 0; r < reps; r++)
        for (k = 0; k < n; k++) {
            acc += fxpb_step(&s, cm[k], cs[k], &dm, &ds);
            acc += dm ^ ds;
        }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%ld %.9f %ld\n", n * reps,
           (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec), acc);
    return 0;
}
"""


def log(msg: str) -> None:
    """Progress on stderr (stdout carries only the table or the JSON object)."""
    print(msg, file=sys.stderr, flush=True)


def best_of(fn: Callable[[], R], repeat: int) -> tuple[float, R]:
    """Best wall time of ``repeat`` calls (time.perf_counter) and the last result."""
    best = float("inf")
    out: R | None = None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    assert out is not None
    return best, out


def tiny(sc: Scenario, duration: float = 0.001) -> Scenario:
    """A few steps of a scenario, for warming up the closed-loop kernels."""
    return dataclasses.replace(sc, name=f"{sc.name}-warmup", trajectory=((duration, None),))


# ---------------------------------------------------------------------------------------------
# 1. fxpmath, written naturally
# ---------------------------------------------------------------------------------------------

_FXPMATH_ROUNDING = {Round.HALF_EVEN: "around", Round.TRUNCATE: "floor",
                     Round.HALF_UP: "around"}  # fxpmath has no half-up; nearest is the closest
_FXPMATH_OVERFLOW = {Overflow.SATURATE: "saturate", Overflow.WRAP: "wrap"}


class FxpmathController:
    """The controller step, node by node, in fxpmath: ``Fxp(a op b, like=T_node)``.

    Constants are Fxp of their values with their own types; registers are carried across
    steps (reset to 0, primed ones take their source's first value).
    """

    def __init__(self, design: Design) -> None:
        self.graph: Graph = design.graph
        self.templates: dict[str, Fxp] = {}
        for n in self.graph:
            if n.op is Op.DELAY:
                continue
            t = design.type_of(n.name)
            self.templates[n.name] = Fxp(
                None, signed=t.fx.signed, n_word=t.fx.wl, n_frac=t.fx.frac,
                rounding=_FXPMATH_ROUNDING[t.rnd], overflow=_FXPMATH_OVERFLOW[t.ovf])
        self.v: dict[str, Fxp] = {}
        for n in self.graph.consts:
            assert n.value is not None
            self.v[n.name] = Fxp(n.value, like=self.templates[n.name])
        for n in self.graph.delays:
            self.v[n.name] = Fxp(0, like=self.templates[self.graph.type_owner(n.name)])
        self.const_mismatch = sum(
            int(self.v[n.name].val) != design.const_raw[n.name] for n in self.graph.consts)
        self.k = 0

    def step(self, code_m: int, code_s: int) -> tuple[int, int]:
        v, tpl, k = self.v, self.templates, self.k
        codes = iter((code_m, code_s))
        for n in self.graph:
            op = n.op
            if op is Op.INPUT:
                v[n.name] = Fxp(next(codes), like=tpl[n.name])
            elif op is Op.CONST:
                continue
            elif op is Op.DELAY:
                if n.prime and k == 0:
                    v[n.name] = v[n.args[0]]
            else:
                a = v[n.args[0]]
                if op is Op.MUL:
                    x = a * v[n.args[1]]
                elif op is Op.ADD:
                    x = a + v[n.args[1]]
                elif op is Op.SUB:
                    x = a - v[n.args[1]]
                elif op is Op.NEG:
                    x = -a
                else:  # CLAMP
                    lim = v[n.args[1]]
                    x = lim if a > lim else (-lim if a < -lim else a)
                v[n.name] = Fxp(x, like=tpl[n.name])
        out = tuple(int(v[o].val) for o in self.graph.outputs)
        for d in self.graph.delays:
            v[d.name] = v[d.args[0]]
        self.k = k + 1
        return out[0], out[1]


def bench_fxpmath(design: Design, codes: np.ndarray, min_steps: int, min_seconds: float
                  ) -> dict[str, Any]:
    """At least ``min_steps`` steps and ``min_seconds`` of fxpmath steps (chunks of 50)."""
    ctl = FxpmathController(design)
    steps = [(int(a), int(b)) for a, b in codes]
    out: list[tuple[int, int]] = []
    t0 = time.perf_counter()
    while len(out) < min_steps or time.perf_counter() - t0 < min_seconds:
        k = len(out)
        out += [ctl.step(a, b) for a, b in steps[k: k + 50]]
    dt = time.perf_counter() - t0
    m_steps = len(out)
    ref = open_loop(design, [codes[:m_steps]])[0][0]
    mism = int(np.any(np.array(out, dtype=np.int64) != ref, axis=1).sum())
    return {"fxpmath_steps": m_steps, "fxpmath_time_s": dt, "fxpmath_steps_per_s": m_steps / dt,
            "fxpmath_dac_mismatch_steps": mism, "fxpmath_const_mismatch": ctl.const_mismatch,
            "fxpmath_ops_per_step": len(design.graph.quantized)}


# ---------------------------------------------------------------------------------------------
# 2. batch designs
# ---------------------------------------------------------------------------------------------

def batch_designs(graph: Graph, ranges: dict[str, tuple[float, float]], n: int
                  ) -> list[Design]:
    """``n`` different designs: WL 18..32 × const WL × rounding × overflow × margin bits."""
    combos = list(itertools.product(range(18, 33), range(16, 21),
                                    ("half-even", "truncate", "half-up"),
                                    ("saturate", "wrap"), (1, 2, 3)))
    rng = np.random.default_rng(SEED)
    order = rng.permutation(len(combos))
    if n > len(combos):
        raise ValueError(f"only {len(combos)} distinct batch designs")
    out = []
    for i in order[:n]:
        wl, cwl, rnd, ovf, mb = combos[int(i)]
        table = {"default": {"wl": wl, "const_wl": cwl, "round": rnd, "overflow": ovf,
                             "margin_bits": mb}}
        d = resolve_design(graph, table, "bench", float_ranges=lambda: ranges,
                           name=f"wl{wl}-c{cwl}-{rnd}-{ovf}-m{mb}")
        if not lower(d).fits_int64:
            raise RuntimeError(f"batch design {d.name} does not fit the int64 engine")
        out.append(d)
    return out


def batch_codes(codes: np.ndarray, B: int, N: int) -> list[np.ndarray]:
    """N steps per run: the trace tiled to length, each run from its own (seeded) offset."""
    L = len(codes)
    reps = (N + L - 1) // L + 1
    tiled = np.tile(codes, (reps, 1))
    rng = np.random.default_rng(SEED + B)
    offs = rng.integers(0, L, size=B)
    return [np.ascontiguousarray(tiled[o: o + N]) for o in offs]


def bench_batch(designs: list[Design], codes: np.ndarray, sizes: Sequence[int],
                single_rate: float, seconds: float, repeat: int) -> dict[str, Any]:
    ncpu = os.cpu_count() or 1
    rate: dict[str, float] = {}
    kern: dict[str, float] = {}
    nsteps: dict[str, int] = {}
    times: dict[str, float] = {}
    setup: dict[str, float] = {}
    for B in sizes:
        models = designs[:B]
        one = [c[:1] for c in batch_codes(codes, B, 1)]
        open_loop_batch(models, one)  # each design's program lowered once (not per call)
        t_setup, _ = best_of(lambda m=models, o=one: open_loop_batch(m, o), repeat)
        # pilot run: N from the measured kernel rate, so each point takes ~``seconds``
        n0 = max(1000, int(single_rate * 0.05 * min(B, ncpu)) // B)
        cl = batch_codes(codes, B, n0)
        t_pilot, _ = best_of(lambda m=models, c=cl: open_loop_batch(m, c), 1)
        kernel_rate = B * n0 / max(t_pilot - t_setup, 1e-6)
        N = int(max(1000, min(5_000_000, kernel_rate * max(seconds - t_setup, 0.1) / B)))
        cl = batch_codes(codes, B, N)
        dt, _ = best_of(lambda m=models, c=cl: open_loop_batch(m, c), repeat)
        key = str(B)
        nsteps[key], times[key], setup[key] = N, dt, t_setup
        rate[key] = B * N / dt
        kern[key] = B * N / max(dt - t_setup, 1e-9)
        log(f"  batch B={B:5d} N={N:8d}: {dt:.3f} s (setup {t_setup:.3f} s), "
            f"{rate[key]:.3e} config-steps/s")
    return {"batch_steps_per_s": rate, "batch_kernel_steps_per_s": kern,
            "batch_n_steps": nsteps, "batch_time_s": times, "batch_setup_s": setup}


# ---------------------------------------------------------------------------------------------
# 3. closed loop
# ---------------------------------------------------------------------------------------------

def float_variants(p: Params, n: int) -> list[Run]:
    """``n`` float runs: the three scenarios in turn, k_p varied by ±10 % (deterministic)."""
    runs = []
    scs = list(p.scenarios)
    groups = (n + len(scs) - 1) // len(scs)
    for i in range(n):
        g = i // len(scs)
        f = 1.0 + 0.2 * (g / max(groups - 1, 1) - 0.5)
        pc = dataclasses.replace(p, controller=dataclasses.replace(
            p.controller, k_p=p.controller.k_p * f))
        runs.append(Run(pc, scs[i % len(scs)], FloatController(build_graph(pc))))
    return runs


def bench_closed_loop(cfg: Config, design: Design, n_batch: int, repeat: int
                      ) -> dict[str, Any]:
    sc = cfg.params.scenario("soft")
    steps = sc.steps(cfg.params.controller.Ts)
    fmodel = FloatController(build_graph(cfg.params))
    t_float, rf = best_of(lambda: simulate([Run(cfg.params, sc, fmodel)]), repeat)
    t_fixed, rx = best_of(lambda: simulate([Run(cfg.params, sc, design)]), repeat)
    out: dict[str, Any] = {
        "closed_loop_steps": steps, "closed_loop_float_s": t_float,
        "closed_loop_fixed_s": t_fixed, "closed_loop_fixed_over_float": t_fixed / t_float,
        "closed_loop_fixed_overflows": int(rx[0].overflow_counts.sum()),
        "closed_loop_fixed_max_pos_diff_lsb": int(np.abs(
            rx[0].codes.astype(np.int64) - rf[0].codes).max()),  # type: ignore[union-attr]
    }
    runs = float_variants(cfg.params, n_batch)
    single: dict[str, float] = {}
    for s in cfg.params.scenarios:
        m = fmodel
        single[s.name], _ = best_of(
            lambda s=s, m=m: simulate([Run(cfg.params, s, m)], record=False), repeat)
    seq = sum(single[r.scenario.name] for r in runs)
    t_batch, _ = best_of(lambda: simulate(runs, record=False), repeat)
    out |= {"float_single_run_s": single, "float_batch_runs": n_batch,
            "float_batch_s": t_batch, "float_batch_sequential_s": seq,
            "float_batch_speedup": seq / t_batch}
    return out


# ---------------------------------------------------------------------------------------------
# 4. word-length sweep
# ---------------------------------------------------------------------------------------------

def bench_sweep(cfg: Config, graph: Graph, ranges: dict[str, tuple[float, float]],
                wls: Sequence[int]) -> dict[str, Any]:
    from fxp_bilateral.explore.sweep import data_nodes, sweep

    # the sweep command's path, from a fresh pipeline (its float reference runs included)
    t0 = time.perf_counter()
    pipe = Pipeline(cfg)
    res_cmd = sweep(pipe, wls, data_nodes(pipe), pipe.scenarios, cfg.params.tolerance)
    t_cmd = time.perf_counter() - t0
    # the bare engine: one simulate batch of the same number of runs
    t0 = time.perf_counter()
    designs = [resolve_design(graph, {"default": {"wl": w, "const_wl": 18}}, "bench",
                              float_ranges=lambda: ranges, name=f"wl{w}") for w in wls]
    t_design = time.perf_counter() - t0
    engines = {"int64" if lower(d).fits_int64 else "pure-python" for d in designs}
    runs = [Run(cfg.params, sc, d) for d in designs for sc in cfg.params.scenarios]
    t0 = time.perf_counter()
    res = simulate(runs, record=False)
    dt = time.perf_counter() - t0
    steps = sum(r.steps for r in res)
    return {"sweep_wls": list(wls), "sweep_runs": len(runs), "sweep_s": t_cmd,
            "sweep_smallest_wl": res_cmd.smallest_wl,
            "sweep_steps_per_s": steps / t_cmd, "sweep_engine_s": dt,
            "sweep_design_resolve_s": t_design, "sweep_steps_total": steps,
            "sweep_engine_steps_per_s": steps / dt, "sweep_engines": sorted(engines)}


def bench_optimize(cfg: Config, quick: bool) -> dict[str, Any]:
    from fxp_bilateral.explore.optimize import optimize

    pipe = Pipeline(cfg)
    nodes = ["x_m", "x_s"] if quick else None
    t0 = time.perf_counter()
    r = optimize(pipe, cfg.params.tolerance, "bits", nodes)
    dt = time.perf_counter() - t0
    s = r.summary()
    return {"optimize_s": dt, "optimize_nodes": len(r.nodes), "optimize_rounds": r.rounds,
            "optimize_designs_simulated": r.evaluations,
            "optimize_uniform_wl": r.uniform_wl, "optimize_bits_uniform": s["uniform"]["bits"],
            "optimize_bits_optimised": s["optimised"]["bits"],
            "optimize_saved_percent": s["saved_percent"]}


def bench_kernels(cfg: Config, design: Design, codes: np.ndarray, graph: Graph,
                  ranges: dict[str, tuple[float, float]], wls: Sequence[int], repeat: int,
                  kinds: Sequence[str] = ("table", "graph", "design")) -> dict[str, Any]:
    """Section 7: the table interpreter, the graph kernel and the design kernel side by side
    (engines/kernel.py): each kind's first call on a cold kernel cache (the compile), the
    controller step on one core (open loop, one design), the closed-loop step (soft
    scenario, fixed point, plant included) and the closed-loop sweep through the sweep
    command's path."""
    import tempfile

    from fxp_bilateral.engines import kernel as kmod

    sc = cfg.params.scenario("soft")
    n_cl = sc.steps(cfg.params.controller.Ts)
    first: dict[str, float] = {}
    step: dict[str, float] = {}
    closed: dict[str, float] = {}
    sweep_s: dict[str, float] = {}
    saved = {k: os.environ.get(k) for k in ("FXPB_KERNEL", "XDG_CACHE_HOME")}
    try:
        with tempfile.TemporaryDirectory(prefix="fxpb-bench-kernels-") as cold:
            for kind in kinds:
                os.environ["FXPB_KERNEL"] = kind
                os.environ["XDG_CACHE_HOME"] = cold  # a cold kernel cache (not numba's vm)
                kmod._loaded.clear()
                t0 = time.perf_counter()
                open_loop(design, [codes[:100]])
                simulate([Run(cfg.params, tiny(sc), design)])
                first[kind] = time.perf_counter() - t0
                if saved["XDG_CACHE_HOME"] is None:
                    del os.environ["XDG_CACHE_HOME"]
                else:
                    os.environ["XDG_CACHE_HOME"] = saved["XDG_CACHE_HOME"]
                t, _ = best_of(lambda: open_loop(design, [codes]), repeat)
                step[kind] = t / len(codes) * 1e9
                t, _ = best_of(lambda: simulate([Run(cfg.params, sc, design)], record=False),
                               repeat)
                closed[kind] = t / n_cl * 1e9
                sweep_s[kind] = bench_sweep(cfg, graph, ranges, wls)["sweep_s"]
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return {"kernel_first_call_s": first, "kernel_step_ns": step,
            "kernel_closed_loop_step_ns": closed, "kernel_sweep_s": sweep_s,
            "compiled_step_ns": step["design"], "closed_loop_step_ns": closed["design"],
            **bench_profile(cfg, design, codes, repeat)}


#: a kernel module whose controller does nothing (outputs stay 0): what is left of a step
#: is the loop around it — and in the closed loop, the plant
EMPTY_STEPS = """@_jit
def _step_fixed(prog, ctl, b, V, k, acc):
    return 0


@_jit
def _step_float(prog, ctl, b, V, k):
    return 0


"""


def bench_profile(cfg: Config, design: Design, codes: np.ndarray, repeat: int
                  ) -> dict[str, Any]:
    """Where a step's time goes: the open loop's and the closed loop's cost with an empty
    controller step (the loop around the step, the ADC/DAC, the metrics, the plant's RK4),
    beside the design kernel's full step (section 7)."""
    from fxp_bilateral.engines import kernel as kmod
    from fxp_bilateral.engines import sim

    prog = sim._program(design.graph)
    empty = kmod.load_source(kmod.module_source(EMPTY_STEPS, kmod.registers_source(prog)))
    true_compiled = sim._compiled
    sc = cfg.params.scenario("soft")
    n_cl = sc.steps(cfg.params.controller.Ts)
    try:
        sim._compiled = lambda *a, **k: empty  # type: ignore[assignment]
        open_loop(design, [codes[:100]])
        simulate([Run(cfg.params, tiny(sc), design)])
        t_open, _ = best_of(lambda: open_loop(design, [codes]), repeat)
        t_closed, _ = best_of(lambda: simulate([Run(cfg.params, sc, design)], record=False),
                              repeat)
    finally:
        sim._compiled = true_compiled  # type: ignore[assignment]
    return {"profile_open_loop_empty_step_ns": t_open / len(codes) * 1e9,
            "profile_closed_loop_empty_step_ns": t_closed / n_cl * 1e9}


#: the engines' first use in a fresh process: float and fixed closed loop, the open loop
ENGINES_FIRST_USE = """
from fxp_bilateral.load import load_config
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.engines.sim import Run, open_loop, simulate
import dataclasses, numpy as np
cfg = load_config(None)
pipe = Pipeline(cfg)
sc = cfg.params.scenario("soft")
sc = dataclasses.replace(sc, trajectory=((0.001, None),))
simulate([Run(cfg.params, sc, pipe.float_model)])
simulate([Run(cfg.params, sc, pipe.design)])
open_loop(pipe.design, [np.zeros((10, 2), dtype=np.int32)])
"""


def bench_first_run() -> dict[str, Any]:
    """Section 8: the main job (``fxp-bilateral flow``) in a fresh process on cold caches —
    numba's (NUMBA_CACHE_DIR) and fxp-bilateral's own (XDG_CACHE_HOME: kernels, Yosys
    reports) — then again warm, without place and route (as the quick start's install,
    which has no fpga extra); and the engines' first use alone (cold, warm)."""
    import shutil
    import subprocess
    import tempfile

    exe = shutil.which("fxp-bilateral", path=os.path.dirname(sys.executable))
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="fxpb-bench-first-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"),
                   XDG_CACHE_HOME=os.path.join(tmp, "cache"))
        env.pop("FXPB_KERNEL", None)
        for label in ("engines_cold_s", "engines_warm_s"):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", ENGINES_FIRST_USE], env=env, check=True,
                           cwd=tmp)
            out[f"first_run_{label}"] = time.perf_counter() - t0
        if exe is None:
            return out
        env["NUMBA_CACHE_DIR"] = os.path.join(tmp, "numba-flow")
        env["FXPB_NO_PNR"] = "1"  # as the quick start's install (no fpga extra: no P&R)
        for key in ("first_run_s", "second_run_s"):
            t0 = time.perf_counter()
            subprocess.run([exe, "flow", "--out", os.path.join(tmp, "build"), "--force"],
                           env=env, check=True, cwd=tmp, stdout=subprocess.DEVNULL)
            out[key] = time.perf_counter() - t0
    return out


def bench_c_step(pipe: Pipeline, codes: np.ndarray, reps: int) -> dict[str, Any]:
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    from fxp_bilateral.targets.verify import write_target

    gcc = shutil.which("gcc")
    if gcc is None:
        return {"c_step_ns": None, "c_step_note": "gcc not found"}
    with tempfile.TemporaryDirectory(prefix="fxpb-bench-") as d:
        w = Path(d)
        write_target(pipe, "c", w)
        (w / "timer.c").write_text(C_TIMER)
        (w / "codes.txt").write_text("".join(f"{a} {b}\n" for a, b in codes))
        subprocess.run([gcc, "-O2", "-std=c99", "-o", str(w / "timer"), str(w / "timer.c"),
                        str(w / "fxpb_controller.c")], check=True, capture_output=True)
        best = None
        for _ in range(3):
            out = subprocess.run([str(w / "timer"), str(w / "codes.txt"), str(reps)],
                                 check=True, capture_output=True, text=True).stdout.split()
            n, t = int(out[0]), float(out[1])
            best = t / n if best is None else min(best, t / n)
    assert best is not None
    return {"c_step_ns": best * 1e9, "c_step_steps": n, "c_compiler": "gcc -O2",
            **bench_hand_step(pipe, codes, reps)}


def bench_hand_step(pipe: Pipeline, codes: np.ndarray, reps: int,
                    scale: dict[str, float] | None = None) -> dict[str, Any]:
    """The paper's controller written by hand in C, double precision (bench/hand_step.c),
    gcc -O2: its DAC codes checked code by code against the float reference's (open loop on
    the same ADC codes), then timed like the generated step. ``scale``: constants the C step
    is given scaled (the check's own test: it must then fail)."""
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    gcc = shutil.which("gcc")
    if gcc is None:
        return {"hand_step_ns": None}
    src = Path(__file__).resolve().parent / "hand_step.c"
    graph = pipe.float_model.graph
    with tempfile.TemporaryDirectory(prefix="fxpb-bench-hand-") as d:
        w = Path(d)
        k = scale or {}
        (w / "consts.txt").write_text("".join(f"{n.name} {n.value * k.get(n.name, 1.0)!r}\n"
                                              for n in graph.consts))
        (w / "codes.txt").write_text("".join(f"{a} {b}\n" for a, b in codes))
        subprocess.run([gcc, "-O2", "-std=c99", "-ffp-contract=off", "-o", str(w / "hand"),
                        str(src), "-lm"], check=True, capture_output=True)
        args = [str(w / "hand"), str(w / "consts.txt"), str(w / "codes.txt")]
        got = np.loadtxt(subprocess.run(args + ["0"], check=True, capture_output=True,
                                        text=True).stdout.splitlines(), dtype=np.int64)
        (ref,), *_ = open_loop(pipe.float_model, [codes])
        same = bool(np.array_equal(got, ref.astype(np.int64)))
        best = None
        for _ in range(3):
            out = subprocess.run(args + [str(reps)], check=True, capture_output=True,
                                 text=True).stdout.split()
            n, t = int(out[0]), float(out[1])
            best = t / n if best is None else min(best, t / n)
    assert best is not None
    return {"hand_step_ns": best * 1e9, "hand_step_equals_float_reference": same}


def bench_simulators(pipe: Pipeline, quick: bool) -> dict[str, Any]:
    import tempfile
    from pathlib import Path

    from fxp_bilateral.errors import UserError
    from fxp_bilateral.targets.registry import target
    from fxp_bilateral.targets.vectors import read_meta
    from fxp_bilateral.targets.verify import required_tools, run_set, write_target

    vec = Path(__file__).resolve().parents[1] / "vectors"
    meta = read_meta(vec)
    # (set, steps): an event-driven simulator is fast while the inputs hold (the first 5,000
    # steps of a scenario), so Icarus and GHDL run the stress set, whose codes move every step
    plan = {"verilator": ("soft", 20_000 if quick else 140_000),
            "icarus": ("stress", 1_000 if quick else 10_000),
            "ghdl": ("stress", 500 if quick else 5_000)}
    out: dict[str, Any] = {}
    for tname in ("verilog", "vhdl"):
        for tb in target(tname).testbenches():
            if tb.name not in plan:
                continue
            key = f"{tname}_{tb.name}"
            try:
                tools = required_tools([tname])
            except UserError as e:
                out[key] = {"note": str(e)}
                continue
            set_name, want = plan[tb.name]
            s = meta["sets"][set_name]
            with tempfile.TemporaryDirectory(prefix="fxpb-bench-") as d:
                w = Path(d)
                write_target(pipe, tname, w / "src")
                (w / "build").mkdir()
                t0 = time.perf_counter()
                cmd = tb.build(w / "src", w / "build", tools)
                t_build = time.perf_counter() - t0
                n = min(want, int(s["steps"]))
                t0 = time.perf_counter()
                r = run_set(cmd, tb, tname, set_name, vec / s["file"], int(s["steps"]), n)
                dt = time.perf_counter() - t0
            out[key] = {"set": set_name, "steps": n, "run_s": dt, "build_s": t_build,
                        "passed": r.passed, "steps_per_s": n / dt}
    return {"simulators": out}


# ---------------------------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------------------------

def _lookup(res: dict[str, Any], key: str) -> float:
    v: Any = res
    for part in key.split("."):
        v = v[part]
    return float(v)


def check_targets(res: dict[str, Any]) -> dict[str, dict[str, Any]]:
    out = {}
    for name, (key, cmp, bound) in TARGETS.items():
        try:
            val = _lookup(res, key)
        except KeyError:
            continue
        met = val >= bound if cmp == ">=" else val <= bound
        # --quick runs smaller sizes (5 word lengths, B <= 100, ...): its figures are not the
        # full-size ones the targets are stated for, so nothing is judged met or missed
        out[name] = {"value": val, "target": f"{cmp} {bound:g}",
                     "met": None if res.get("quick") else bool(met)}
    return out


def run(quick: bool) -> dict[str, Any]:
    res: dict[str, Any] = {"quick": quick}
    t_all = time.perf_counter()
    cfg = load_config(None)
    graph = build_graph(cfg.params)
    soft = cfg.params.scenario("soft")

    log("warm-up (numba compile or disk-cache load of every kernel used) ...")
    t0 = time.perf_counter()
    pipe = Pipeline(cfg)
    design = pipe.design
    fmodel = pipe.float_model
    simulate([Run(cfg.params, tiny(soft), fmodel)])
    simulate([Run(cfg.params, tiny(soft), design)])
    ranges = pipe.float_ranges  # float closed loop, all scenarios, ranges tracked
    codes = pipe.float_runs([soft])[0].codes
    assert codes is not None
    open_loop(design, [codes[:100]])
    vm.pure()
    res["warmup_s"] = time.perf_counter() - t0
    res["trace_steps"] = len(codes)
    res["default_design_max_exact_bits"] = lower(design).max_work_bits

    repeat = 3
    # --- 1 ------------------------------------------------------------------------------
    m_fxp, s_fxp = (20, 0.2) if quick else (200, 2.0)
    log(f"1. fxpmath step, >= {m_fxp} steps and >= {s_fxp} s ...")
    res |= bench_fxpmath(design, codes, m_fxp, s_fxp)
    log("   compiled open loop, full trace ...")
    trace = codes if not quick else codes[:50_000]
    t_ours, _ = best_of(lambda: open_loop(design, [trace]), repeat)
    res["compiled_open_loop_steps"] = len(trace)
    res["compiled_open_loop_s"] = t_ours
    res["compiled_open_loop_steps_per_s"] = len(trace) / t_ours
    res["fxpmath_ratio"] = res["compiled_open_loop_steps_per_s"] / res["fxpmath_steps_per_s"]
    # diagnostic: the same types with round-half-up / truncate instead of half-even
    for rnd in ("half-up", "truncate"):
        table = dict(cfg.types)
        table["default"] = {**table.get("default", {}), "round": rnd}
        d_r = resolve_design(graph, table, "bench", float_ranges=lambda: ranges, name=rnd)
        t_r, _ = best_of(lambda d_r=d_r: open_loop(d_r, [trace]), repeat)
        res[f"compiled_open_loop_{rnd.replace('-', '_')}_steps_per_s"] = len(trace) / t_r

    d_wide = resolve_design(graph, {"default": {"wl": 40, "const_wl": 40}}, "bench",
                            float_ranges=lambda: ranges, name="wl40")
    assert not lower(d_wide).fits_int64
    m_pure = 1000 if quick else 10_000
    log(f"   pure-Python exact VM (WL 40 design, {lower(d_wide).max_work_bits}-bit intermediates)"
        f" x {m_pure} ...")
    with use_kernel("table"):
        t_pure, _ = best_of(lambda: open_loop(d_wide, [codes[:m_pure]]), 1)
    log(f"   the same design on its compiled double-word design kernel, {len(trace)} steps ...")
    with use_kernel("design"):
        t0 = time.perf_counter()
        open_loop(d_wide, [codes[:10]])
        res["wide_kernel_first_call_s"] = time.perf_counter() - t0
        t_wide, _ = best_of(lambda: open_loop(d_wide, [trace]), repeat)
    res["pure_vm_wl40_steps"] = m_pure
    res["pure_vm_wl40_steps_per_s"] = m_pure / t_pure
    res["wide_steps_per_s"] = len(trace) / t_wide
    m_ref = 500 if quick else 5000
    log(f"   node-by-node reference (default design) x {m_ref} ...")
    pairs = [(int(a), int(b)) for a, b in codes[:m_ref]]
    t_ref, _ = best_of(lambda: reference.fixed_run(design, pairs), 1)
    res["reference_steps"] = m_ref
    res["reference_steps_per_s"] = m_ref / t_ref

    # --- 2 ------------------------------------------------------------------------------
    sizes = (1, 10, 100) if quick else (1, 10, 100, 1000)
    log(f"2. batch engine, B = {sizes}, resolving {max(sizes)} designs ...")
    t0 = time.perf_counter()
    designs = batch_designs(graph, ranges, max(sizes))
    res["batch_design_resolve_s"] = time.perf_counter() - t0
    res |= bench_batch(designs, codes, sizes, res["compiled_open_loop_steps_per_s"],
                       0.15 if quick else 1.5, 1 if quick else 2)
    if not quick:  # the largest batch again on the graph kernel (one kernel, 1000 designs)
        with use_kernel("graph"):
            g = bench_batch(designs, codes, sizes[-1:], res["compiled_open_loop_steps_per_s"],
                            1.5, 2)
        res["batch_graph_kernel_steps_per_s"] = g["batch_steps_per_s"]

    # --- 3 ------------------------------------------------------------------------------
    log("3. closed loop, soft scenario, float vs fixed; float batch ...")
    res |= bench_closed_loop(cfg, design, 12 if quick else 64, 1 if quick else repeat)

    # --- 4 ------------------------------------------------------------------------------
    wls = list(range(12, 33, 5)) if quick else list(range(12, 33))
    log(f"4. closed-loop fixed sweep, {len(wls)} WL x {len(cfg.params.scenarios)} scenarios ...")
    res |= bench_sweep(cfg, graph, ranges, wls)

    # --- 5 ------------------------------------------------------------------------------
    log("5. optimize (bits) on the default config" + (" (2 nodes)" if quick else "") + " ...")
    res |= bench_optimize(cfg, quick)

    # --- 6 ------------------------------------------------------------------------------
    log("6. generated C step (gcc -O2); HDL simulators on the committed vectors ...")
    res |= bench_c_step(pipe, codes, 2 if quick else 20)
    res |= bench_simulators(pipe, quick)

    # --- 7 ------------------------------------------------------------------------------
    log("7. compiled kernels: table interpreter, graph kernel, design kernel ...")
    res |= bench_kernels(cfg, design, codes, graph, ranges, wls, 1 if quick else repeat,
                         ("table", "design") if quick else ("table", "graph", "design"))

    if res.get("c_step_ns"):
        res["compiled_over_c_step"] = res["compiled_step_ns"] / res["c_step_ns"]

    # --- 8 ------------------------------------------------------------------------------
    if not quick:  # minutes of cold compiles: not a smoke test's
        log("8. first run: the engines and the main job (flow) on cold caches, then warm ...")
        res |= bench_first_run()

    res["total_bench_s"] = time.perf_counter() - t_all
    res["machine"] = {"cpu_count": os.cpu_count(), "python": platform.python_version(),
                      "numpy": np.__version__, "numba": _version("numba"),
                      "fxpmath": _version("fxpmath"), "platform": platform.platform()}
    res["targets"] = check_targets(res)
    return res


def _version(mod: str) -> str:
    try:
        return str(__import__(mod).__version__)
    except Exception:  # noqa: BLE001
        return "?"


def _fmt(v: float) -> str:
    if isinstance(v, int) or (abs(v) >= 1e4 or (v and abs(v) < 1e-2)):
        return f"{v:.3e}" if not isinstance(v, int) else f"{v:d}"
    return f"{v:.3f}"


def print_table(r: dict[str, Any]) -> None:
    rows: list[tuple[str, str]] = []

    def row(label: str, value: str) -> None:
        rows.append((label, value))

    def section(title: str) -> None:
        rows.append(("", ""))
        rows.append((f"== {title}", ""))

    mode = " (--quick sizes)" if r["quick"] else ""
    section(f"setup{mode}")
    row("warm-up (numba compile / cache load, excluded below)", f"{r['warmup_s']:.2f} s")
    row("machine", f"{r['machine']['cpu_count']} CPUs, Python {r['machine']['python']}, "
        f"numba {r['machine']['numba']}, fxpmath {r['machine']['fxpmath']}")

    section("1. one configuration, controller step (default design)")
    row(f"fxpmath Fxp(a op b, like=T), {r['fxpmath_ops_per_step']} ops/step, "
        f"{r['fxpmath_steps']} steps", f"{r['fxpmath_steps_per_s']:.1f} steps/s")
    row("  fxpmath DAC codes differing from the exact engine",
        f"{r['fxpmath_dac_mismatch_steps']} of {r['fxpmath_steps']} steps")
    row(f"compiled engine, open_loop, {r['compiled_open_loop_steps']} steps",
        f"{r['compiled_open_loop_steps_per_s']:.3e} steps/s ({r['compiled_open_loop_s']:.3f} s)")
    row("fxpmath_ratio (compiled / fxpmath)", f"{r['fxpmath_ratio']:.0f} x")
    row("  diagnostic: same types, round half-up / truncate",
        f"{r['compiled_open_loop_half_up_steps_per_s']:.3e} / "
        f"{r['compiled_open_loop_truncate_steps_per_s']:.3e} steps/s")
    row(f"pure-Python exact VM (vm.pure(), WL-40 design), {r['pure_vm_wl40_steps']} steps",
        f"{r['pure_vm_wl40_steps_per_s']:.3e} steps/s")
    row("  the same design on its compiled double-word kernel (wide_steps_per_s, default)",
        f"{r['wide_steps_per_s']:.3e} steps/s "
        f"({r['wide_steps_per_s'] / r['pure_vm_wl40_steps_per_s']:.0f}x)")
    row(f"node-by-node reference.fixed_run (default design), {r['reference_steps']} steps",
        f"{r['reference_steps_per_s']:.3e} steps/s")

    section("2. batch engine over B different designs (open loop)")
    for b, v in r["batch_steps_per_s"].items():
        row(f"B = {b:>4}, N = {r['batch_n_steps'][b]:>7} steps",
            f"{v:.3e} config-steps/s  ({r['batch_time_s'][b]:.3f} s, setup "
            f"{r['batch_setup_s'][b]:.3f} s; kernel-only {r['batch_kernel_steps_per_s'][b]:.3e})")
    for b, v in r.get("batch_graph_kernel_steps_per_s", {}).items():
        row(f"  B = {b}, graph kernel (FXPB_KERNEL=graph)", f"{v:.3e} config-steps/s")

    section(f"3. closed loop, soft scenario ({r['closed_loop_steps']} steps)")
    row("float closed loop", f"{r['closed_loop_float_s']:.3f} s")
    row("fixed closed loop (default design)", f"{r['closed_loop_fixed_s']:.3f} s")
    row("closed_loop_fixed_over_float", f"{r['closed_loop_fixed_over_float']:.2f}")
    row("  fixed vs float: max |Δ position code|, overflows",
        f"{r['closed_loop_fixed_max_pos_diff_lsb']} LSB, {r['closed_loop_fixed_overflows']}")
    single = ", ".join(f"{k} {v:.3f} s" for k, v in r["float_single_run_s"].items())
    row("float single runs (record=False)", single)
    row(f"float batch of {r['float_batch_runs']} runs (one simulate call)",
        f"{r['float_batch_s']:.3f} s")
    row(f"{r['float_batch_runs']} single runs (sum of single-run times)",
        f"{r['float_batch_sequential_s']:.3f} s")
    row("  batch speed-up", f"{r['float_batch_speedup']:.2f} x")

    section("4. closed-loop fixed word-length sweep")
    row(f"sweep command path: {len(r['sweep_wls'])} WL ({r['sweep_wls'][0]}.."
        f"{r['sweep_wls'][-1]}) x 3 scenarios = {r['sweep_runs']} runs",
        f"{r['sweep_s']:.3f} s ({r['sweep_steps_per_s']:.3e} steps/s; smallest WL "
        f"{r['sweep_smallest_wl']})")
    row("  bare engine, one simulate batch", f"{r['sweep_engine_s']:.3f} s "
        f"({r['sweep_engine_steps_per_s']:.3e} steps/s, engine {', '.join(r['sweep_engines'])})")

    section("5. per-node optimisation (bits)")
    row(f"optimize, {r['optimize_nodes']} nodes, {r['optimize_rounds']} rounds, "
        f"{r['optimize_designs_simulated']} designs simulated", f"{r['optimize_s']:.1f} s")
    row(f"  bits: best uniform WL {r['optimize_uniform_wl']} -> per node",
        f"{r['optimize_bits_uniform']} -> {r['optimize_bits_optimised']} "
        f"({r['optimize_saved_percent']:g} % saved)")

    section("6. generated code")
    row("C controller step (gcc -O2, soft scenario's codes)",
        "gcc not found" if r["c_step_ns"] is None else
        f"{r['c_step_ns']:.1f} ns/step ({r['c_step_steps']} steps)")
    if r.get("hand_step_ns") is not None:
        same = "equal" if r["hand_step_equals_float_reference"] else "NOT equal"
        row("hand-written C step, double precision (bench/hand_step.c, gcc -O2)",
            f"{r['hand_step_ns']:.1f} ns/step (DAC codes {same} to the float reference's)")
    for k, v in r["simulators"].items():
        row(f"{k.replace('_', ' / ')} testbench" + (f", {v['set']} set" if "set" in v else ""),
            v["note"] if "note" in v else
            f"{v['steps_per_s']:.3e} steps/s ({v['steps']} steps in {v['run_s']:.2f} s, "
            f"build {v['build_s']:.1f} s{'' if v['passed'] else ', FAILED'})")

    section("7. compiled kernels (FXPB_KERNEL; engines/kernel.py)")
    c = r["c_step_ns"]
    for kind in r["kernel_step_ns"]:
        ratio = "" if c is None else f", {r['kernel_step_ns'][kind] / c:.1f}x the C step"
        row(f"{kind}: first call, cold kernel cache", f"{r['kernel_first_call_s'][kind]:.2f} s")
        row(f"{kind}: controller step, one design, one core",
            f"{r['kernel_step_ns'][kind]:.1f} ns/step{ratio}")
        row(f"{kind}: closed-loop step (soft, fixed, plant included)",
            f"{r['kernel_closed_loop_step_ns'][kind]:.1f} ns/step")
        row(f"{kind}: sweep, sweep command's path", f"{r['kernel_sweep_s'][kind]:.2f} s")
    row("profile: open-loop step, controller empty (the loop around it)",
        f"{r['profile_open_loop_empty_step_ns']:.1f} ns/step")
    row("profile: closed-loop step, controller empty (plant RK4, ADC/DAC, metrics)",
        f"{r['profile_closed_loop_empty_step_ns']:.1f} ns/step")
    row("wide design (WL 40, 79-bit intermediates), compiled double-word kernel "
        "(wide_steps_per_s)", f"{r['wide_steps_per_s']:.3e} steps/s")

    section("8. first run (cold numba and kernel caches, fresh process)")
    for key, label in (("first_run_engines_cold_s", "engines' first use, cold"),
                       ("first_run_engines_warm_s", "engines' first use, warm"),
                       ("first_run_s", "fxp-bilateral flow, cold (first_run_s)"),
                       ("second_run_s", "fxp-bilateral flow, warm")):
        if key in r:
            row(label, f"{r[key]:.1f} s")

    section("targets")
    for name, t in r["targets"].items():
        verdict = ("not judged (--quick sizes)" if t["met"] is None else
                   "MET" if t["met"] else "NOT MET")
        row(name, f"{_fmt(t['value'])}  {verdict}")
    row("total benchmark time", f"{r['total_bench_s']:.1f} s")

    w = max(len(a) for a, _ in rows) + 2
    for a, b in rows:
        print(f"{a:<{w}}{b}" if b else a)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true", help="print exactly one JSON object")
    ap.add_argument("--quick", action="store_true", help="smaller sizes (smoke test, < 60 s)")
    args = ap.parse_args(argv)
    res = run(args.quick)
    if args.json:
        print(json.dumps(res, indent=2, sort_keys=True))
    else:
        print_table(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
