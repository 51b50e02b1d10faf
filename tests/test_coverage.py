"""Coverage-directed vectors: what the golden vectors exercise (per cell that can overflow the
steps above and below its range, per Boolean the steps true and false), sides the range
analysis proves impossible, and the directed set that takes the sides the scenario and stress
sets leave — checked against an independent count, against real runs, and by a planted fault
that only the directed set finds."""

from __future__ import annotations

import copy
import json
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fxp_bilateral.engines.kernel import use_kernel
from fxp_bilateral.engines.sim import overflow_sides
from fxp_bilateral.load import config_from_dict
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Op
from fxp_bilateral.netlist import ir_python
from fxp_bilateral.netlist.reach import ranges
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.coverage import Coverage, reachable
from fxp_bilateral.targets.directed import hits, segments
from fxp_bilateral.targets.verify import required_tools, run_set, write_target

from .conftest import need_tool
from .helpers import NARROW, stress_codes
from .test_axes import _doc
from .test_bad_input import exe


def _pipe(doc: dict[str, Any], controller: str | None = None) -> Pipeline:
    return Pipeline(config_from_dict(copy.deepcopy(doc), "c.toml", controller=controller))


def test_overflow_sides_agree_with_the_netlist_evaluator() -> None:
    """Per cell, the steps above and below its range on the compiled engine and on the
    table interpreter equal the netlist's own Python evaluator's (prim by prim, Python
    integers), integer by integer; a narrow design that wraps and saturates both ways."""
    pipe = _pipe({"types": NARROW})
    codes = stress_codes(1200, seed=9)
    OH, OL, _ = overflow_sides(pipe.design, [codes])
    with use_kernel("table"):
        TH, TL, _ = overflow_sides(pipe.design, [codes])
    _, st = ir_python.run(pipe.netlist, [(int(a), int(b)) for a, b in codes])
    nq = pipe.netlist.n_flags
    hi = np.array([st.high.get(j, 0) for j in range(nq)])
    lo = np.array([st.counts.get(j, 0) - st.high.get(j, 0) for j in range(nq)])
    assert np.array_equal(OH[0], hi) and np.array_equal(OL[0], lo)
    assert np.array_equal(TH[0], hi) and np.array_equal(TL[0], lo)
    assert hi.sum() > 0 and lo.sum() > 0  # both sides occur: the comparison means something


def _filter_graph(k: float, x_bits: int = 8) -> Any:
    """z = z[k−1] + k·(x − z[k−1]) on an 8-bit input, a compare that is always true, a
    product of a clamped value that can pass the DAC range above but not below."""
    b = GraphBuilder()
    b.input("pos_m", x_bits, "x")
    b.input("pos_s", x_bits, "unused")
    b.const("k", k, "filter share")
    b.const("big", 1000.0, "beyond any 8-bit code")
    b.const("lim", 3.0, "limit")
    b.const("gain", 2.0 ** 15 / 3.0 + 1.0, "codes per unit, a little more than full scale")
    b.delay("z_prev", "z")
    b.op("e", Op.SUB, "pos_m", "z_prev")
    b.op("d", Op.MUL, "k", "e")
    b.op("z", Op.ADD, "z_prev", "d")
    b.op("small", Op.LT, "pos_m", "big")
    b.op("c", Op.CLAMP, "z", "lim")
    b.op("one", Op.SELECT, "small", "c", "lim")
    b.output("dac_m", Op.MUL, "gain", "one", bits=16)
    b.output("dac_s", Op.NEG, "pos_s", bits=16)
    return b.build(["dac_m", "dac_s"])


def test_the_range_analysis_proves_what_no_input_reaches() -> None:
    """A first-order filter stays within its input's range (its wide type never saturates);
    the same loop with k > 1 is no filter and may; a compare of an 8-bit code with 1000 is
    never false; a product of a value clamped to ±3 by a gain just above full scale can pass
    the DAC range on both sides. And every side proven impossible is 0 steps on real runs."""
    from fxp_bilateral.fixedpoint.design import resolve_design
    from fxp_bilateral.netlist.lowering import lower

    base = {"default": {"wl": 20, "const_wl": 18},
            "nodes": {"z": "<±20,12>", "e": "<±20,10>", "d": "<±20,10>"}}
    wrap = copy.deepcopy(base)  # a wrapping e could turn the move around: no filter
    wrap["nodes"]["e"] = {"type": "<±20,10>", "overflow": "wrap"}
    for k, filt, types in ((0.25, True, base), (1.5, False, base), (0.25, False, wrap)):
        d = resolve_design(_filter_graph(k), types, "t", float_ranges=lambda: {
            n: (-300.0, 300.0) for n in ("e", "d", "z", "c", "one", "dac_m", "dac_s")})
        nl = lower(d)
        cells, bools = reachable(nl)
        assert (cells["z"] == (False, False)) is filt, (k, cells["z"])
        assert bools["small"] == (True, False)
        assert cells["dac_m"] == (True, True)
        rng, _, _ = ranges(nl)
        assert (rng["z"][1] < nl.cell("z").hi) is filt
        runs = [stress_codes(3000, seed=s).astype(np.int32) // 256 for s in (1, 2)]
        runs += [np.full((2000, 2), v, dtype=np.int32) for v in (-128, 127)]
        OH, OL, _ = overflow_sides(d, runs)
        for c in nl.cells:
            if c.name in cells:
                up, down = cells[c.name]
                assert up or not OH[:, c.flag].any(), c.name
                assert down or not OL[:, c.flag].any(), c.name


def test_every_unreachable_side_stays_at_zero_on_every_segment() -> None:
    """Soundness on the built-ins: what the analysis proves impossible never happens on the
    directed search's segments, the stress codes and a run of noise (every cell, both ways)."""
    for ctl in ("smc", "smc_fc"):
        pipe = _pipe({}, ctl)
        cells, bools = reachable(pipe.netlist)
        runs = [*segments(16, 2), stress_codes(20000, seed=4)]
        got = set().union(*hits(pipe.design, runs, [0] * len(runs)))
        impossible = {f"{n} {s}" for n, (h, lo) in cells.items()
                      for s, ok in (("high", h), ("low", lo)) if not ok}
        impossible |= {f"{n} {s}" for n, (t, f) in bools.items()
                       for s, ok in (("true", t), ("false", f)) if not ok}
        assert impossible and not impossible & got, (ctl, impossible & got)


def _vectors(tmp: Path, doc: dict[str, Any], name: str, *extra: str) -> tuple[Path, str]:
    cfg = tmp / f"{name}.toml"
    from fxp_bilateral.config import config_to_toml

    cfg.write_text(config_to_toml(config_from_dict(copy.deepcopy(doc), "c.toml")))
    out = tmp / name
    r = subprocess.run([exe(), "vectors", "--config", str(cfg), "--out", str(out), *extra],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return out, r.stdout


def test_the_directed_set_covers_what_the_others_leave(tmp_path: Path) -> None:
    """``vectors`` adds a directed set for the sides the scenario and stress sets leave; meta
    counts every side over all sets (a recount of the sets' own files with the table
    interpreter agrees); the line it prints says what is covered and what is not. A planted
    fault on a side only the directed set takes — the C code's value one below the bound when
    that cell saturates high — passes every other set and fails the directed one."""
    gcc = need_tool("gcc")
    doc = _doc(1)
    out, text = _vectors(tmp_path, doc, "v", "--scenario", "tap")
    meta = json.loads((out / "meta.json").read_text())
    assert meta["sets"]["directed"]["kind"] == "directed"
    cov = Coverage.from_json(meta["coverage"])
    assert cov.uncovered() == meta["coverage_uncovered"]
    assert cov.summary() in text
    reach, covered, unreach = cov.sides
    assert unreach > 0 and covered > 0
    names = list(meta["sets"])
    codes = [np.loadtxt(out / meta["sets"][n]["file"], usecols=(0, 1), dtype=np.int64
                        ).astype(np.int32) for n in names]
    pipe = _pipe(doc)
    with use_kernel("table"):
        OH, OL, _ = overflow_sides(pipe.design, codes)
    for c in pipe.netlist.cells:
        if c.name in meta["coverage"]:
            m = meta["coverage"][c.name]
            for side, n in (("high", int(OH[:, c.flag].sum())), ("low", int(OL[:, c.flag].sum()))):
                assert m[side] == ("unreachable" if m[side] == "unreachable" else n), c.name
    # what the directed set adds: the sides it takes that the other sets leave at 0
    base = json.loads(json.dumps(meta["coverage"]))
    others = [i for i, n in enumerate(names) if n != "directed"]
    only = [n for n, m in base.items() if "high" in m and m["high"] != "unreachable"
            and int(OH[others, pipe.netlist.cell(n).flag].sum()) == 0 and m["high"] > 0]
    assert only, "the directed set takes no side the others leave"
    cell = only[0]
    src = tmp_path / "c"
    write_target(pipe, "c", src)
    path = src / "fxpb_controller.c"
    text = path.read_text()
    pat = re.compile(rf"(    n_{cell} = \(int64_t\)fxpb_sat64\((r_{cell}_), [^;]*?, "
                     rf"(INT64_C\(-?\d+\)), s->flags, \d+\));")
    m = pat.search(text)
    assert m is not None, cell
    path.write_text(text[:m.start()] + f"{m[1]} - ({m[2]} > {m[3]});" + text[m.end():])
    from fxp_bilateral.targets.registry import target

    tb = target("c").testbenches()[0]
    work = tmp_path / "build"
    work.mkdir()
    cmd = tb.build(src, work, required_tools(["c"]) | {"gcc": gcc})
    for name, s in meta["sets"].items():
        r = run_set(cmd, tb, "c", name, out / s["file"], int(s["steps"]), None)
        assert r.passed == (name != "directed"), (cell, name, r.message)


def test_a_device_of_three_axes_is_covered_on_every_axis(tmp_path: Path) -> None:
    """Three axes with per-axis masses: the coverage counts every axis (axis k on its own
    constants), the directed set has the same codes on every axis and each axis's outputs."""
    doc = _doc(3)
    doc["plant"] = {"m_s": [0.035, 0.05, 0.03]}
    doc["scenarios"] = {"tap": doc["scenarios"]["tap"]}
    out, text = _vectors(tmp_path, doc, "v3", "--scenario", "tap")
    meta = json.loads((out / "meta.json").read_text())
    assert meta["axes"] == 3 and meta["sets"]["directed"]["axes"] == 3
    lines = (out / "directed.txt").read_text().splitlines()
    ins = [ln.split()[:2] for ln in lines]
    assert ins[0::3] == ins[1::3] == ins[2::3]
    outs = [ln.split()[2:4] for ln in lines]
    assert outs[0::3] != outs[1::3]  # axis 1's constants
    assert "coverage:" in text and meta["coverage_uncovered"] == Coverage.from_json(
        meta["coverage"]).uncovered()


@pytest.mark.parametrize("bad", ["high", "true"])
def test_coverage_round_trips_through_meta(bad: str) -> None:
    cov = Coverage((("a", 3, None), ("b", 0, 2)), (("p", 5, 0),))
    again = Coverage.from_json(json.loads(json.dumps(cov.to_json())))
    assert again == cov and again.uncovered() == ["b high", "p false"]
    assert again.sides == (5, 3, 1)
    assert bad in json.dumps(cov.to_json())


def test_a_per_axis_clamp_limit_is_a_range_and_a_wrong_proof_is_refused() -> None:
    """Was (an independent review): a clamp's limit per axis, [1, 3], gave the exact range
    of clamp(|x| + 5) as 3 … 3, so y = c − 3 (unsigned) was 'impossible' below 0 while axis 0
    takes it on every step; now the corners bound it, and coverage refuses, loudly, a side
    the analysis calls impossible that a run takes."""
    from fxp_bilateral.errors import ToolFailure
    from fxp_bilateral.fixedpoint.design import resolve_design
    from fxp_bilateral.netlist.lowering import lower
    from fxp_bilateral.targets import coverage as cov_mod

    b = GraphBuilder()
    b.input("pos_m", 8, "x")
    b.input("pos_s", 8, "u")
    b.const("five", 5.0)
    b.const("three", 3.0)
    b.const("lim", [1.0, 3.0])
    b.op("ax", Op.ABS, "pos_m")
    b.op("a", Op.ADD, "ax", "five")
    b.op("c", Op.CLAMP, "a", "lim")
    b.op("y", Op.SUB, "c", "three")
    b.output("dac_m", Op.ADD, "y", "pos_s", bits=16)
    b.output("dac_s", Op.NEG, "pos_s", bits=16)
    types = {"default": {"wl": 20, "const_wl": 18},
             "nodes": {"y": "<+20,10>", "a": "<±20,10>", "ax": "<±20,10>", "c": "<±20,10>"}}
    d = resolve_design(b.build(["dac_m", "dac_s"]), types, "t", float_ranges=lambda: {
        n: (-300.0, 300.0) for n in ("ax", "a", "c", "y", "dac_m", "dac_s")})
    nl = lower(d)
    rng, cells, _ = ranges(nl)
    assert rng["c"] == (1 << 10, 3 << 10) and cells["y"] == (False, True)
    codes = np.zeros((10, 2), dtype=np.int32)
    got = cov_mod.coverage(d, [codes, codes], [0, 1])
    assert ("y", None, 10) in got.cells
    real = cov_mod.ranges
    try:  # the old, wrong proof: the same runs are refused, naming the side
        cov_mod.ranges = lambda n: (real(n)[0], {**real(n)[1], "y": (False, False)},
                                    real(n)[2])
        with pytest.raises(ToolFailure, match=r"y low \(10 steps\) impossible"):
            cov_mod.coverage(d, [codes, codes], [0, 1])
    finally:
        cov_mod.ranges = real
