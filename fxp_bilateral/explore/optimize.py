"""Per-node word-length optimisation: the cheapest design meeting the tolerance on every
scenario with zero overflows.

1. **Safe start**: the best *uniform* word length (every optimised node at one WL, IWLs from the
   ranges) that meets the tolerance with no overflow, found by one batched sweep; it is also
   the baseline the savings are reported against (the word-length literature's figure).
2. **Greedy descent**, step sizes 4, 2, then 1 bit. A round evaluates, in one batch, every
   single move (one node's WL lowered by the step) on every scenario; then, in a second batch,
   the combinations of the valid moves in order of their gain (all of them, the first half,
   the first quarter, …). It takes the best valid candidate — the largest cost reduction, then
   the smallest error, then the graph order — and repeats; when no single move of the step is
   valid the step halves; the search ends when no 1-bit move is valid. Combinations make a
   round take many bits at once; every accepted design was itself simulated and met the
   tolerance.
3. **Verification** of the result on every scenario (the last round ran it) and on the stress
   set (open loop, random and extreme codes): the nodes it drives into overflow are reported
   against the uniform design's.

Deterministic: the same inputs give the same design (every choice is ordered, the engine is
exact).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..config import Config
from ..engines.kernel import expect_graph
from ..engines.sim import open_loop
from ..engines.stimulus import stress_codes
from ..errors import UserError
from ..fixedpoint.design import Design
from ..fixedpoint.types_table import explicit_types
from ..netlist.lowering import lower
from ..params import Scenario
from ..run import Run
from ..tolerance import Tolerance, tolerance_spec
from .cost import cost_of
from .evaluate import DesignFigures, Progress, evaluate
from .sweep import data_nodes, design_with, sweep

Log = Callable[[str], None]
STEPS = (4, 2, 1)
#: designs a search simulates per node, about (the default: 1423 for 51 nodes)
SEARCH_DESIGNS_PER_NODE = 28


@dataclass
class Candidate:
    wl: dict[str, int]
    design: Design
    cost: tuple[int, int]
    figures: DesignFigures | None = None


@dataclass
class OptResult:
    cost_kind: str
    tolerance: Tolerance
    nodes: tuple[str, ...]
    uniform_wl: int
    uniform: Candidate
    best: Candidate
    rounds: int
    evaluations: int
    runtime_s: float
    stress_overflow_nodes: dict[str, list[str]] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        def figs(c: Candidate) -> dict[str, Any]:
            assert c.figures is not None
            return {"cost": c.cost[0], "bits": c.cost[1],
                    "pos_diff_max_lsb": c.figures.pos_diff_max_lsb,
                    "force_diff_max_lsb": c.figures.force_diff_max_lsb,
                    "overflow_count": c.figures.overflow_count,
                    "design_hash": c.design.hash}
        u, b = figs(self.uniform), figs(self.best)
        return {"cost_kind": self.cost_kind,
                "tolerance": {"adc": self.tolerance.adc, "dac": self.tolerance.dac,
                              "overflow": 0, "figures": self.tolerance.figures,
                              "beyond": self.tolerance.beyond},
                "uniform_wl": self.uniform_wl, "uniform": u, "optimised": b,
                "saved": u["cost"] - b["cost"],
                "saved_percent": round(100 * (u["cost"] - b["cost"]) / u["cost"], 2)
                if u["cost"] else 0.0,
                "saved_bits": u["bits"] - b["bits"],
                "word_lengths": dict(self.best.wl), "rounds": self.rounds,
                "evaluations": self.evaluations, "runtime_s": round(self.runtime_s, 2),
                "stress_overflow_nodes": self.stress_overflow_nodes}

    def format(self) -> str:
        s = self.summary()
        u, b = s["uniform"], s["optimised"]
        unit = {"bits": "bits", "dsp48e": "DSP48E", "lut": "LUT (netlist estimate)"}
        kind = unit[self.cost_kind]
        lines = [
            f"optimised {len(self.nodes)} nodes for {kind}: tolerance {_spec(self.tolerance)}"
            ", zero overflows, on "
            f"{len(self.best.figures.by_scenario)} "
            "scenarios" if self.best.figures else "",
            f"{'':24s} {'cost':>8s} {'bits':>6s} {'position':>9s} {'force':>6s} {'ovf':>4s}",
            f"{'best uniform WL ' + str(self.uniform_wl):24s} {u['cost']:8d} {u['bits']:6d} "
            f"{u['pos_diff_max_lsb']:9d} {u['force_diff_max_lsb']:6d} {u['overflow_count']:4d}",
            f"{'per-node (optimised)':24s} {b['cost']:8d} {b['bits']:6d} "
            f"{b['pos_diff_max_lsb']:9d} {b['force_diff_max_lsb']:6d} {b['overflow_count']:4d}",
            f"saved {s['saved']} {kind} ({s['saved_percent']:g} %)"
            + (f" and {s['saved_bits']} bits" if self.cost_kind != "bits" else "")
            + f" against the best uniform word length, in {self.rounds} rounds, "
            f"{self.evaluations} designs simulated, {self.runtime_s:.1f} s",
            "word lengths: " + ", ".join(f"{n} {w}" for n, w in self.best.wl.items()),
        ]
        new = sorted(set(self.stress_overflow_nodes.get("optimised", [])) -
                     set(self.stress_overflow_nodes.get("uniform", [])))
        lines.append("stress set: overflows in " + (", ".join(new) if new else "no node") +
                     " beyond the uniform design's "
                     f"({len(self.stress_overflow_nodes.get('uniform', []))} nodes)")
        return "\n".join(ln for ln in lines if ln)


class _Search:
    def __init__(self, pipe: Run, nodes: Sequence[str], scenarios: Sequence[Scenario],
                 tol: Tolerance, cost_kind: str, jobs: int, scheduler: str | None,
                 progress: Progress | None) -> None:
        self.pipe, self.nodes, self.scenarios = pipe, list(nodes), list(scenarios)
        self.tol = dataclasses.replace(tol, overflow=0)  # zero overflows
        self.cost_kind, self.jobs, self.scheduler, self.progress = (cost_kind, jobs,
                                                                    scheduler, progress)
        self.evaluations = 0

    def make(self, wl: dict[str, int]) -> Candidate | None:
        d = design_with(self.pipe, wl, "candidate")
        if isinstance(d, str):
            return None
        return Candidate(dict(wl), d, cost_of(lower(d), self.cost_kind, self.nodes,
                                              self.pipe.cfg.params.hardware.const_mult))

    def run(self, cands: list[Candidate]) -> list[Candidate]:
        """Simulate the candidates (one batch); returns those meeting the tolerance."""
        figs = evaluate(self.pipe, [c.design for c in cands], self.scenarios, self.jobs,
                        self.scheduler, self.progress, stop_beyond=self.tol)
        self.evaluations += len(cands)
        for c, f in zip(cands, figs, strict=True):
            c.figures = f
        return [c for c in cands if c.figures is not None and c.figures.meets(self.tol)]


def _order(c: Candidate, names: list[str]) -> tuple[Any, ...]:
    assert c.figures is not None
    return (c.cost, c.figures.error_key(), [c.wl[n] for n in names])


def optimize(pipe: Run, tolerance: Tolerance, cost_kind: str = "bits",
             nodes: Sequence[str] | None = None, scenarios: Sequence[Scenario] | None = None,
             jobs: int = 1, scheduler: str | None = None, progress: Progress | None = None,
             log: Log = lambda s: None, uniform_range: tuple[int, int] = (8, 40)
             ) -> OptResult:
    """The search of the module doc."""
    t0 = time.perf_counter()
    names = list(nodes) if nodes else data_nodes(pipe)
    scs = list(scenarios) if scenarios else pipe.scenarios
    # about 28 designs per node in all (26 rounds, 1423 designs for 51 nodes on the
    # default): the graph kernel's compile pays within one search (engines/kernel.py)
    steps = SEARCH_DESIGNS_PER_NODE * len(names) * sum(
        sc.steps(pipe.cfg.params.controller.Ts) for sc in scs)
    with expect_graph(steps):
        return _optimize(pipe, tolerance, cost_kind, names, scs, jobs, scheduler, progress, log,
                         uniform_range, t0)


def _optimize(pipe: Run, tolerance: Tolerance, cost_kind: str, names: list[str],
              scs: list[Scenario], jobs: int, scheduler: str | None,
              progress: Progress | None, log: Log, uniform_range: tuple[int, int], t0: float
              ) -> OptResult:
    s = _Search(pipe, names, scs, tolerance, cost_kind, jobs, scheduler, progress)
    log(f"  best uniform word length ({uniform_range[0]}..{uniform_range[1]}) ...")
    uni = sweep(pipe, range(uniform_range[0], uniform_range[1] + 1), names, scs, s.tol, jobs,
                scheduler, progress, stop_early=True)
    s.evaluations += sum(p.figures is not None for p in uni.points)
    uniform_wl = uni.smallest_meeting(skip_refused=True)
    start = None if uniform_wl is None else s.make({n: uniform_wl for n in names})
    if uniform_wl is None or start is None:
        raise UserError(f"optimize: no uniform word length in {uniform_range[0]}.."
                        f"{uniform_range[1]} meets the tolerance with zero overflows; "
                        "loosen --tolerance")
    start.figures = next(p.figures for p in uni.points if p.wl == uniform_wl)
    log(f"  start: uniform WL {uniform_wl}, cost {start.cost[0]}")
    best = start
    rounds = 0
    for step in STEPS:
        while True:
            rounds += 1
            singles = [c for c in (s.make({**best.wl, n: best.wl[n] - step})
                                   for n in names if best.wl[n] - step >= 1) if c]
            singles = [c for c in singles if c.cost < best.cost]
            good = sorted(s.run(singles), key=lambda c: _order(c, names))
            if not good:
                break
            combos = []
            k = len(good)
            while k > 1:  # all valid moves, the first half, the first quarter, ...
                wl = dict(best.wl)
                for c in good[:k]:
                    moved = next(n for n in names if c.wl[n] != best.wl[n])
                    wl[moved] = c.wl[moved]
                cand = s.make(wl)
                if cand is not None and cand.cost < best.cost:
                    combos.append(cand)
                k //= 2
            good += s.run(combos) if combos else []
            best = min(good, key=lambda c: _order(c, names))
            log(f"  round {rounds} (step {step}): cost {best.cost[0]}, bits {best.cost[1]}, "
                f"{len(good)} valid candidates")
    # verify on the stress set: which nodes extreme codes drive into overflow
    codes = stress_codes(bits=pipe.cfg.params.sensors.adc_bits)
    stress: dict[str, list[str]] = {}
    n_axes = pipe.cfg.params.axes.n if pipe.graph.per_axis else 1  # every axis's constants
    for label, c in (("uniform", start), ("optimised", best)):
        _, oc, _, _ = open_loop(c.design, [codes] * n_axes, axes=range(n_axes))
        stress[label] = [n.name for n, k in zip(c.design.graph.quantized, oc.sum(axis=0),
                                                strict=True) if k]
    # the tolerance searched with (zero overflows): the written config and its header agree
    return OptResult(cost_kind, s.tol, tuple(names), uniform_wl, start, best, rounds,
                     s.evaluations, time.perf_counter() - t0, stress)


def _spec(t: Tolerance) -> str:
    return tolerance_spec(t).rsplit(", overflow=", 1)[0]


def config_of(pipe: Run, res: OptResult) -> tuple[Config, str]:
    """The optimised design as a config and its header: the input config's tables and every
    node's explicit type (so it does not depend on re-derived ranges). Deterministic: no
    runtime, no paths."""
    s = res.summary()
    u, b = s["uniform"], s["optimised"]
    t = res.tolerance
    parts = []
    if t.figures > 0:
        parts.append(f"position error RMS and force error RMS\nin contact within "
                     f"{100 * t.figures:g} % of the float reference's + 1 LSB")
    if t.beyond > 0:
        parts.append(f"at most {100 * t.beyond:g} % of the steps with\nposition > {t.adc:g} "
                     f"ADC LSB (closed loop), and as many with force > {t.dac:g} DAC LSB "
                     "(open loop)")
    if not parts:
        parts.append(f"position <= {t.adc:g} ADC LSB (closed loop),\nforce <= {t.dac:g} DAC "
                     "LSB (open loop)")
    judged = ("Tolerance against the float reference on every scenario: "
              + "; ".join(parts) + ", zero overflows.\n")
    header = (
        f"Per-node word lengths from fxp-bilateral optimize --cost {res.cost_kind}.\n"
        + judged +
        f"Cost ({res.cost_kind}): {b['cost']}, against {u['cost']} for the best uniform word "
        f"length ({res.uniform_wl} bits):\nsaved {s['saved']} ({s['saved_percent']:g} %). "
        f"Worst differences: position {b['pos_diff_max_lsb']} ADC LSB, force "
        f"{b['force_diff_max_lsb']} DAC LSB.")
    table = explicit_types(res.best.design, dict(pipe.cfg.types))
    # the tolerance the design was found against: the printed next step judges by it
    params = dataclasses.replace(pipe.cfg.params, tolerance=res.tolerance)
    return dataclasses.replace(pipe.cfg, params=params, types=table), header
