"""One set of golden vectors: input codes, expected output codes and sticky flags per period
(the file format: :mod:`.vectors`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class VectorSet:
    name: str
    kind: str  #: "closed-loop" (a scenario) or "stress" (open loop)
    codes: np.ndarray  #: (N, inputs) ADC codes in
    dac: np.ndarray  #: (N, outputs) expected DAC codes out
    first_overflow: np.ndarray  #: (nq,) first step each node overflowed, −1 never
    overflow_counts: np.ndarray  #: (nq,)
    #: ``[axes] n`` > 1: the sets of axes 1 … n−1 (this one is axis 0's); the file holds n
    #: lines per period, axis 0 first
    axes: tuple[VectorSet, ...] = ()

    @property
    def steps(self) -> int:
        return len(self.codes)

    @property
    def every_axis(self) -> tuple[VectorSet, ...]:
        """Axis 0's set, then the other axes'."""
        return (self, *self.axes)

    def flags(self) -> np.ndarray:
        """(N,) sticky flag words as Python ints (bit j: node j overflowed at or before k)."""
        words = np.zeros(self.steps, dtype=object)
        words[:] = 0
        for j, k0 in enumerate(self.first_overflow):
            if k0 >= 0:
                words[int(k0):] = words[int(k0):] | (1 << j)
        return words

    def lines(self) -> list[str]:
        """One line per period of this axis: every input code, every output code (the graph's
        order), the flag word."""
        fl = self.flags()
        return [" ".join(map(str, c + d)) + f" {f:x}\n"
                for c, d, f in zip(self.codes.tolist(), self.dac.tolist(), fl, strict=True)]

    def text(self) -> str:
        """The file: one line per period, or with several axes n lines per period (axis 0
        first)."""
        if not self.axes:
            return "".join(self.lines())
        per = [v.lines() for v in self.every_axis]
        return "".join(line for k in range(self.steps) for line in (p[k] for p in per))
