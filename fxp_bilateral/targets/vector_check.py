"""Golden vectors are checked before anything writes them, whichever engine wrote them.

The vectors are the ground truth every target is judged by, and the engine that records them
is chosen per run (``FXPB_KERNEL``, and under ``auto`` by what the kernel cache holds). So
every vector folder, before it is written (``vectors``, the main job, ``regenerate``), is held
against two other computations of the same controller on the same input codes:

* the **table interpreter** (:mod:`fxp_bilateral.engines.vm`, compiled, one program for every
  design) open loop on every step of every set of every axis, where the design's integers fit
  its int64 path;
* the **node-by-node reference** (:func:`fxp_bilateral.engines.reference.fixed_run`: the graph
  walked on Python integers with :func:`~fxp_bilateral.fixedpoint.fxtype.requantize`) on the
  stress and directed sets of every axis: their first :data:`REFERENCE_STEPS` steps (the
  stress set's sample every kind of input it holds: walks, both rails, full-scale steps and
  jumps, uniform random codes), or every step for an exact design (intermediates above 62
  bits, whose interpreter runs on Python integers: there the reference is the only other
  engine).

DAC codes, first overflow steps and overflow counts must be equal, integer by integer; a
difference is a defect of the tool, and the vectors are not written
(:class:`~fxp_bilateral.errors.ToolFailure`, exit status 1).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence

import numpy as np

from ..engines.kernel import use_kernel
from ..engines.reference import fixed_run
from ..engines.sim import open_loop
from ..errors import ToolFailure
from ..fixedpoint.design import Design
from ..netlist.lowering import lower
from .vector_set import VectorSet

__all__ = ["check_sets"]


#: stress-set steps the reference checks on an int64 design (the stress codes' first tenth)
REFERENCE_STEPS = 2_000


def check_sets(design: Design, sets: Sequence[VectorSet]) -> None:
    """Refuse (ToolFailure) vector sets the interpreter or the reference disagrees with."""
    every = [(s.name, k, v) for s in sets for k, v in enumerate(s.every_axis)]
    fits = lower(design).fits_int64
    if fits and every:
        with use_kernel("table"):
            out, OC, OF, _ = open_loop(design, [v.codes for _, _, v in every],
                                       axes=[k for _, k, _ in every])
        for (name, k, v), o, oc, of in zip(every, out, OC, OF, strict=True):
            _same(design, v, name, k, o, of, oc, "the table interpreter")
    for name, k, v in every:
        if v.kind not in ("stress", "directed"):  # the open-loop sets
            continue
        n = min(v.steps, REFERENCE_STEPS) if fits else v.steps
        dac, st = fixed_run(design.at_axis(k), [(int(a), int(b)) for a, b in v.codes[:n]])
        q = design.graph.quantized
        first = np.array([st.overflow_first.get(m.name, -1) for m in q], dtype=np.int64)
        counts = np.array([st.overflow_counts.get(m.name, 0) for m in q], dtype=np.int64)
        part = dataclasses.replace(v, codes=v.codes[:n], dac=v.dac[:n],
                                   first_overflow=np.where(v.first_overflow < n,
                                                           v.first_overflow, -1))
        _same(design, part, name, k, np.array(dac, dtype=np.int64).reshape(part.dac.shape),
              first, counts if n == v.steps else None, "the node-by-node reference")


def _same(design: Design, v: VectorSet, name: str, axis: int, dac: np.ndarray,
          first: np.ndarray, counts: np.ndarray | None, who: str) -> None:
    """The set's DAC codes, first overflow steps and (unless None: a prefix of the set)
    overflow counts equal ``who``'s, else the first difference as a ToolFailure."""
    engine = f"FXPB_KERNEL={os.environ.get('FXPB_KERNEL', 'auto')}"
    where = f"vector set {name}" + (f", axis {axis}" if v.axes or axis else "")
    fix = (f"the vectors are not written; this is a defect of fxp-bilateral (please report "
           f"it with the config); {engine}: try FXPB_KERNEL=table")
    outs = design.graph.outputs
    bad = np.argwhere(np.asarray(v.dac, dtype=np.int64) != dac)
    if len(bad):
        step, j = (int(x) for x in bad[0])
        raise ToolFailure(f"{where}, step {step}: the engine gives {outs[j]} = "
                          f"{int(v.dac[step, j])}, {who} {int(dac[step, j])}; {fix}")
    for j, node in enumerate(design.graph.quantized):
        a, b = int(v.first_overflow[j]), int(first[j])
        c, d = (int(v.overflow_counts[j]), int(counts[j])) if counts is not None else (0, 0)
        if a != b or c != d:
            n_a, n_b = (f", {c} overflows", f", {d}") if counts is not None else ("", "")
            raise ToolFailure(f"{where}: the engine's overflow flag of {node.name} (first step "
                              f"{a}{n_a}) differs from {who}'s (first step {b}{n_b}); {fix}")
