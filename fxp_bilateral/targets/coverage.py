"""What the golden vectors exercise: per cell that can leave its range, the steps it
saturated or wrapped above the range (``high``) and below it (``low``); per Boolean cell, the
steps it was true and false — counted over every set of every axis (the controller in open
loop on each set's input codes, which is how every target computes them).

A side the range analysis proves impossible is ``unreachable`` (:mod:`..netlist.reach`): a
cell's rounded result cannot pass that bound, or a comparison's operand ranges cannot give
that answer. Every other side
is *reachable* as far as the analysis can tell, and a vector set that leaves one at 0 steps
leaves that path of every target untested (a fault there passes every testbench)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..engines.sim import overflow_sides, record_nodes
from ..errors import ToolFailure
from ..fixedpoint.design import Design
from ..netlist.lowering import lower
from ..netlist.netlist import Netlist
from ..netlist.reach import ranges

#: a side's count, or None: proven unreachable
Count = int | None


@dataclass(frozen=True)
class Coverage:
    """Per cell that can overflow its (high, low) steps, per Boolean cell its (true, false)
    steps, in evaluation order (None: unreachable)."""

    cells: tuple[tuple[str, Count, Count], ...]
    booleans: tuple[tuple[str, Count, Count], ...]

    def uncovered(self) -> list[str]:
        """The reachable sides no step took: ``"z_m high"``, ``"dead false"`` …"""
        out = []
        for rows, sides in ((self.cells, ("high", "low")), (self.booleans, ("true", "false"))):
            for name, *counts in rows:
                out += [f"{name} {s}" for s, c in zip(sides, counts, strict=True) if c == 0]
        return out

    @property
    def sides(self) -> tuple[int, int, int]:
        """(reachable sides, of them covered, unreachable sides)."""
        every = [c for rows in (self.cells, self.booleans) for _, *cs in rows for c in cs]
        reach = [c for c in every if c is not None]
        return len(reach), sum(1 for c in reach if c > 0), len(every) - len(reach)

    def summary(self) -> str:
        """One line: the sides covered, the unreachable ones, what is left uncovered."""
        reach, covered, unreach = self.sides
        line = (f"coverage: {covered} of {reach} reachable sides covered ({len(self.cells)} "
                f"cells that can overflow: high/low; {len(self.booleans)} Booleans: "
                f"true/false), {unreach} proven unreachable")
        left = self.uncovered()
        return line + (f"; NOT covered: {', '.join(left)}" if left else "")

    def to_json(self) -> dict[str, dict[str, int | str]]:
        """``meta.json`` ``coverage``: per node its sides' steps, ``"unreachable"`` for a side
        proven impossible."""
        def val(c: Count) -> int | str:
            return "unreachable" if c is None else c
        out: dict[str, dict[str, int | str]] = {}
        for name, hi, lo in self.cells:
            out[name] = {"high": val(hi), "low": val(lo)}
        for name, t, f in self.booleans:
            out[name] = {"true": val(t), "false": val(f)}
        return out

    @classmethod
    def from_json(cls, data: dict[str, dict[str, int | str]]) -> Coverage:
        """The coverage ``meta.json`` holds (:meth:`to_json`)."""
        def val(v: int | str) -> Count:
            return None if v == "unreachable" else int(v)
        return cls(tuple((n, val(d["high"]), val(d["low"])) for n, d in data.items()
                         if "high" in d),
                   tuple((n, val(d["true"]), val(d["false"])) for n, d in data.items()
                         if "true" in d))


def reachable(nl: Netlist) -> tuple[dict[str, tuple[bool, bool]], dict[str, tuple[bool, bool]]]:
    """Per cell that can overflow, whether it can pass its range (above, below); per Boolean
    cell whether it can be (true, false), by :func:`ranges`."""
    _, cells, bools = ranges(nl)
    return cells, bools


def coverage(design: Design, codes: Sequence[np.ndarray], axes: Sequence[int]
             ) -> Coverage:
    """The coverage of the design's controller fed ``codes`` (open loop, run b from reset on
    axis ``axes[b]``), every run's steps counted together; a ToolFailure when a run takes a
    side the range analysis proves impossible (its defect, reported loudly)."""
    nl = lower(design)
    cells, bools = reachable(nl)
    high: dict[str, int] = {}
    low: dict[str, int] = {}
    true: dict[str, int] = {}
    false: dict[str, int] = {}
    if codes:
        OH, OL, _ = overflow_sides(design, codes, axes)
        flags = {c.name: c.flag for c in nl.cells}
        high = {n: int(OH[:, flags[n]].sum()) for n in cells}
        low = {n: int(OL[:, flags[n]].sum()) for n in cells}
        names = list(bools)
        true = dict.fromkeys(names, 0)
        if names:
            for rec in record_nodes(design, codes, names, axes):
                for j, n in enumerate(names):
                    true[n] += int(np.count_nonzero(np.asarray(rec[:, j], dtype=np.int64)))
        steps = sum(len(c) for c in codes)
        false = {n: steps - true[n] for n in names}
    cell_rows, wrong = _rows(cells, high, low, ("high", "low"))
    bool_rows, wrong_b = _rows(bools, true, false, ("true", "false"))
    if wrong + wrong_b:
        raise ToolFailure(f"the range analysis proves {', '.join(wrong + wrong_b)} impossible, "
                          "yet the runs take it; this is a defect of fxp-bilateral (please "
                          "report it with the config)")
    return Coverage(cell_rows, bool_rows)


def _rows(reach: dict[str, tuple[bool, bool]], first: dict[str, int], second: dict[str, int],
          sides: tuple[str, str]) -> tuple[tuple[tuple[str, Count, Count], ...], list[str]]:
    """Per node its two sides' counts (None where proven impossible), and the impossible
    sides a run took anyway."""
    rows, wrong = [], []
    for n, oks in reach.items():
        counts = (first.get(n, 0), second.get(n, 0))
        wrong += [f"{n} {s} ({c} steps)" for s, ok, c in zip(sides, oks, counts, strict=True)
                  if not ok and c]
        hi, lo = (c if ok else None for ok, c in zip(oks, counts, strict=True))
        rows.append((n, hi, lo))
    return tuple(rows), wrong
