"""The directed vector set: input codes searched so that every reachable side (:mod:`.coverage`)
the scenario and stress sets leave at 0 steps occurs — a cell saturating or wrapping above and
below its range, a Boolean both true and false.

The search is greedy over a fixed family of input segments (:func:`segments`: holds at the
rails and between them, steps, square waves of several periods in and out of phase, ramps,
seeded noise), each :data:`SEGMENT` steps: round by round, every candidate is run open loop
from reset after the segments chosen so far (on every axis of the device: each its constants),
and the one that takes the most sides still missing is appended, until none takes another or
:data:`MAX_SEGMENTS` are chosen. Deterministic: the same design gives the same set."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..engines.sim import overflow_sides
from ..fixedpoint.design import Design
from ..netlist.lowering import lower
from .coverage import reachable

#: steps of one candidate segment (one control period each)
SEGMENT = 300
#: steps of a long hold (an integrator, a slow observer: driven until it saturates)
LONG = 20000
#: at most this many segments in the directed set
MAX_SEGMENTS = 24
#: the seed of the noise segments
SEED = 20260


def segments(bits: int, n_inputs: int, seed: int = SEED) -> list[np.ndarray]:
    """The candidate segments: (steps, n_inputs) int32 input codes each, SEGMENT steps (a
    long hold: LONG)."""
    top, bot = (1 << (bits - 1)) - 1, -(1 << (bits - 1))
    levels = [bot, bot // 2, -(top >> 4), 0, top >> 4, top // 2, top]
    k = np.arange(SEGMENT)
    rs = np.random.default_rng(seed)
    out: list[np.ndarray] = []

    def pair(a: np.ndarray, b: np.ndarray) -> None:
        cols = [a, b] + [a] * (n_inputs - 2)
        out.append(np.clip(np.stack(cols[:n_inputs], axis=1), bot, top).astype(np.int32))
    for a in (bot, 0, top):  # holds at the rails and at zero, every combination, short and long
        for b in (bot, 0, top):
            pair(np.full(SEGMENT, a), np.full(SEGMENT, b))
            if a != b:
                pair(np.full(LONG, a), np.full(LONG, b))
    for v in levels:  # a step from rest to a level, both inputs together and opposed
        x = np.where(k < SEGMENT // 3, 0, v)
        pair(x, x)
        pair(x, -x)
    for per in (2, 6, 30, 150):  # square waves between the rails
        sq = np.where((k // (per // 2 or 1)) % 2 == 0, top, bot)
        pair(sq, sq)
        pair(sq, -sq)
        pair(sq, np.zeros(SEGMENT))
    for slope in (8, 128, 2048):  # ramps up and down
        r = k * slope
        pair(r, r)
        pair(-r, r)
        pair(r, -r)
    kl = np.arange(LONG)
    half = top // 2
    for per in (1000, 4000):  # a held difference under a common-mode square wave
        cm = np.where((kl // (per // 2)) % 2 == 0, half, -half)
        for dm in (half, -half):
            pair(cm + dm, cm - dm)
    for slope in (4, -4, 16, -16):  # … and under a common-mode sawtooth (a steady motion)
        cm = (kl * slope) % (2 * half) - half
        for dm in (half, -half):
            pair(cm + dm, cm - dm)
    for _ in range(4):  # noise over the full range and small random walks
        pair(rs.integers(bot, top + 1, SEGMENT), rs.integers(bot, top + 1, SEGMENT))
        w = np.cumsum(rs.integers(-40, 41, size=(SEGMENT, 2)), axis=0)
        pair(w[:, 0], w[:, 1])
    return out


def hits(design: Design, codes: Sequence[np.ndarray], axes: Sequence[int]) -> list[set[str]]:
    """Per run (run b from reset on axis ``axes[b]``) the sides it takes: ``"z_m high"``,
    ``"dead false"`` …"""
    nl = lower(design)
    cells, bools = reachable(nl)
    OH, OL, R = overflow_sides(design, codes, axes, track_ranges=bool(bools))
    flags = {c.name: c.flag for c in nl.cells}
    out: list[set[str]] = [set() for _ in codes]
    for n in cells:
        for b in range(len(codes)):
            if OH[b, flags[n]]:
                out[b].add(f"{n} high")
            if OL[b, flags[n]]:
                out[b].add(f"{n} low")
    if bools:  # a Boolean's range over the run: 1 at most once true, 0 at least once false
        assert R is not None
        idx = {n.name: i for i, n in enumerate(design.graph)}
        for n in bools:
            for b in range(len(codes)):
                if int(R[b, idx[n], 1]) >= 1:
                    out[b].add(f"{n} true")
                if int(R[b, idx[n], 0]) <= 0:
                    out[b].add(f"{n} false")
    return out


def directed_codes(design: Design, missing: Sequence[str], bits: int, n_axes: int = 1
                   ) -> tuple[np.ndarray, set[str]]:
    """The directed set's input codes (the same on every axis) for the sides ``missing``,
    and the sides of them it takes; empty codes when nothing is missing or no segment
    takes a side. Each chosen segment is then cut to the fewest steps that keep every side
    taken (a long hold: as long as its integrator needs)."""
    n_in = len(design.graph.inputs)
    want = set(missing)
    chosen: list[np.ndarray] = []
    taken: set[str] = set()
    cands = segments(bits, n_in)
    axes = list(range(n_axes))

    def covers(parts: Sequence[np.ndarray], runs: Sequence[np.ndarray] = ()) -> list[set[str]]:
        tries = [np.concatenate([*parts, r]) for r in runs] if runs else [np.concatenate(parts)]
        per = hits(design, [t for t in tries for _ in axes], axes * len(tries))
        return [set().union(*per[i * n_axes:(i + 1) * n_axes]) & want for i in range(len(tries))]
    empty = np.zeros((0, n_in), dtype=np.int32)
    for _ in range(MAX_SEGMENTS):
        if not want - taken:
            break
        got = covers([empty, *chosen], cands)
        best = max(range(len(cands)), key=lambda i: (len(got[i] - taken), -i))
        if not got[best] - taken:
            break
        chosen.append(cands[best])
        taken |= got[best]
    for i, seg in enumerate(chosen):  # the shortest prefix of each segment that keeps all
        lo, hi = 1, len(seg)
        while lo < hi:
            mid = (lo + hi) // 2
            trial = [*chosen[:i], seg[:mid], *chosen[i + 1:]]
            if covers(trial)[0] >= taken:
                hi = mid
            else:
                lo = mid + 1
        chosen[i] = seg[:lo]
    return (np.concatenate(chosen) if chosen else empty), taken


#: at most this many directed sets (each from reset)
MAX_SETS = 3


def directed_sets(design: Design, missing: Sequence[str], bits: int, n_axes: int = 1
                  ) -> list[tuple[np.ndarray, set[str]]]:
    """Directed sets, each from reset (:func:`directed_codes`): the first for ``missing``,
    each next one for what the ones before leave (a side a segment takes from reset but not
    after the state the earlier segments left), until one takes nothing new."""
    out: list[tuple[np.ndarray, set[str]]] = []
    left = list(missing)
    for _ in range(MAX_SETS):
        codes, taken = directed_codes(design, left, bits, n_axes)
        if not taken:
            break
        out.append((codes, taken))
        left = [s for s in left if s not in taken]
    return out
