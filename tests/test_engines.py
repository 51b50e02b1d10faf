"""The compiled engines against the node-by-node reference, integer by integer."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from fxp_bilateral.controllers import build_graph
from fxp_bilateral.engines.reference import fixed_run
from fxp_bilateral.engines.sim import open_loop, open_loop_batch
from fxp_bilateral.fixedpoint.design import Design, resolve_design
from fxp_bilateral.netlist.netlist import lower
from fxp_bilateral.params import Params

from .helpers import stress_codes

GRAPH = build_graph(Params())
#: a fixed range for every node: the derived IWLs then depend only on the word length
RANGES = {n.name: (-1.5, 1.5) for n in GRAPH}

DESIGNS: dict[str, dict[str, Any]] = {
    "wl25-he-sat": {"default": {"wl": 25}},
    "wl14-trunc-wrap": {"default": {"wl": 14, "const_wl": 10, "round": "truncate",
                                    "overflow": "wrap"}},
    "wl20-halfup-mixed": {"default": {"wl": 20, "round": "half-up"},
                          "groups": {"observer": {"wl": 30, "overflow": "wrap"}},
                          "nodes": {"u_c": "<±12,-2>", "dac_m": {"round": "truncate"}}},
    "wl40-python-int": {"default": {"wl": 40, "const_wl": 40}},
}


def design(name: str) -> Design:
    return resolve_design(GRAPH, DESIGNS[name], name, float_ranges=lambda: RANGES, name=name)


@pytest.mark.parametrize("name", list(DESIGNS))
def test_engine_matches_reference_bit_for_bit(name: str) -> None:
    d = design(name)
    codes = stress_codes(2500, seed=3)
    ref, st = fixed_run(d, [tuple(c) for c in codes])
    out, OC, OF, _ = open_loop(d, [codes])
    assert np.array_equal(out[0], np.array(ref, dtype=np.int64))
    counts = np.array([st.overflow_counts.get(n.name, 0) for n in GRAPH.quantized])
    first = np.array([st.overflow_first.get(n.name, -1) for n in GRAPH.quantized])
    assert np.array_equal(OC[0], counts)
    assert np.array_equal(OF[0], first)
    if name != "wl25-he-sat":
        assert counts.sum() > 0  # the stress codes do drive these designs into overflow


def test_python_int_path_is_taken_and_exact_beyond_int64() -> None:
    d = design("wl40-python-int")
    assert not lower(d).fits_int64 and lower(d).max_work_bits > 62
    assert lower(design("wl25-he-sat")).fits_int64


def test_batch_of_mixed_designs_equals_single_runs() -> None:
    ds = [design(n) for n in ("wl25-he-sat", "wl14-trunc-wrap", "wl20-halfup-mixed")]
    codes = [stress_codes(1500, seed=s) for s in (4, 5, 6)]
    outs, OC, OF, _ = open_loop_batch(ds, codes)
    for b, (d, c) in enumerate(zip(ds, codes, strict=True)):
        single, oc, of, _ = open_loop(d, [c])
        assert np.array_equal(outs[b], single[0])
        assert np.array_equal(OC[b], oc[0]) and np.array_equal(OF[b], of[0])


def test_reference_checker_detects_a_one_lsb_difference() -> None:
    """The comparison used above fails on a single corrupted output code."""
    d = design("wl25-he-sat")
    codes = stress_codes(500, seed=3)
    ref, _ = fixed_run(d, [tuple(c) for c in codes])
    out, *_ = open_loop(d, [codes])
    bad = out[0].copy()
    bad[123, 1] += 1
    assert np.array_equal(out[0], np.array(ref))
    assert not np.array_equal(bad, np.array(ref))
