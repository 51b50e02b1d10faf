"""The resource-shared HDL datapath: the list scheduler on a graph whose optimal schedule is
known, the period check, and N = 1 and N = 2 multiplier units bit-exact in Icarus, Verilator
and GHDL on every vector set of the default design and on an overflowing design."""

from __future__ import annotations

import dataclasses
import json
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli
from fxp_bilateral.errors import UserError
from fxp_bilateral.fixedpoint.design import resolve_design
from fxp_bilateral.load import load_config
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Op
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.netlist.schedule import list_schedule
from fxp_bilateral.netlist.share import shared_schedule
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.hw_report import find_yosys, hw_report
from fxp_bilateral.targets.vectors import read_meta
from fxp_bilateral.targets.verify import verify
from fxp_bilateral.targets.writer import render_target

from .conftest import IN_CI, VECTORS, need_tool
from .helpers import NARROW, write_stress_vectors


def four_products():  # type: ignore[no-untyped-def]
    """y = (k1·x1 + k2·x2) + (k3·x1 + k4·x2): four products ready in stage 1, then a sum
    tree. Types hold every value exactly (no rounding, no saturation: additions are one
    logic level, products' quantizers none), so the optimal schedule is known by hand."""
    b = GraphBuilder()
    b.input("x1", 8)
    b.input("x2", 8)
    for i in range(1, 5):
        b.const(f"k{i}", float(2 * i + 1))
    b.op("p1", Op.MUL, "k1", "x1")
    b.op("p2", Op.MUL, "k2", "x2")
    b.op("p3", Op.MUL, "k3", "x1")
    b.op("p4", Op.MUL, "k4", "x2")
    b.op("s1", Op.ADD, "p1", "p2")
    b.op("s2", Op.ADD, "p3", "p4")
    b.output("y", Op.ADD, "s1", "s2", bits=16)
    g = b.build(("y",))
    types = {"nodes": {**{f"k{i}": "<±5,5>" for i in range(1, 5)},
                       **{f"p{i}": "<±14,14>" for i in range(1, 5)},
                       "s1": "<±15,15>", "s2": "<±15,15>", "y": "<±16,16>"}}
    return lower(resolve_design(g, types, "four"))


@pytest.mark.parametrize("n, issue, loads, latency", [
    (1, [1, 2, 3, 4], [4], 6),  # one product per stage; the last one's sums in stage 5
    (2, [1, 1, 2, 2], [2, 2], 4),
    (3, [1, 1, 1, 2], [1, 1, 2], 4),
    (4, [1, 1, 1, 1], [1, 1, 1, 1], 3),  # all in stage 1, quantized and summed in stage 2
])
def test_list_schedule_of_four_products(n: int, issue: list[int], loads: list[int],
                                        latency: int) -> None:
    nl = four_products()
    assert all(not c.can_overflow and c.shift == 0 for c in nl.cells)
    s = list_schedule(nl, n, max_levels=6)
    assert sorted(s.slots[f"p{i}"].product_stage for i in range(1, 5)) == issue
    assert s.latency == latency
    assert s.units is not None and sorted(len(u.products) for u in s.units) == loads
    assert list_schedule(nl, None, max_levels=6).latency == 3  # the parallel datapath


def test_values_share_registers_by_lifetime() -> None:
    """N = 1: p1 (value in stage 2) is last read by s1 in stage 3, whose own value is written
    at the end of that stage and read by y in stage 5; p3 (stage 4) is read in stage 5; p2,
    p4, s2 are read in their own stage (no register). p1 and s1 share a register (left
    edge: s1 is written as p1 is last read), p3 overlaps s1: two registers for three values,
    each as wide as its widest value."""
    s = list_schedule(four_products(), 1, max_levels=6)
    assert s.registers is not None
    where = {v: k for k, vals in enumerate(s.registers) for v in vals}
    assert set(where) == {"p1", "s1", "p3"}
    assert where["p1"] == where["s1"] != where["p3"] and len(s.registers) == 2
    assert s.register_widths[where["s1"]] == 15 and s.register_widths[where["p3"]] == 14


def test_a_too_small_period_names_the_smallest_unit_count() -> None:
    nl = four_products()
    with pytest.raises(UserError, match=r"smallest number of multiplier units that fits is 2"):
        shared_schedule(nl, 1, max_levels=6, period_cycles=4)
    assert shared_schedule(nl, 2, max_levels=6, period_cycles=4).latency == 4
    with pytest.raises(UserError, match="with any number of units"):
        shared_schedule(nl, 1, max_levels=6, period_cycles=2)


def test_the_default_design_shares_its_products() -> None:
    nl = Pipeline().netlist
    one = shared_schedule(nl, 1, 6, 800)
    two = shared_schedule(nl, 2, 6, 800)
    assert one.units and len(one.units) == 1 and len(one.units[0].products) == 23
    assert one.dsp48e == 2  # 32 × 18: the 32-bit velocity feeds g·m·v
    assert two.units and len(two.units) == 2 and two.dsp48e == 3  # the wide ones together
    assert one.latency <= 800 and two.latency <= one.latency


def shared(n: int, types: dict | None = None) -> Pipeline:  # type: ignore[type-arg]
    base = load_config(None)
    p = base.params
    cfg = dataclasses.replace(base, params=dataclasses.replace(
        p, hardware=dataclasses.replace(p.hardware, dsp=n)))
    if types is not None:
        cfg = dataclasses.replace(cfg, types=types, source="narrow")
    return Pipeline(cfg)


@pytest.mark.parametrize("n", [1, 2])
def test_shared_datapath_bit_exact_on_every_vector_set(n: int) -> None:
    for t in ("verilator", "iverilog", "vvp", "ghdl", "make", "g++"):
        need_tool(t)
    res = verify(shared(n), ["verilog", "vhdl"], VECTORS)
    assert all(r.passed for r in res), [r.message for r in res if not r.passed]
    sets = set(read_meta(VECTORS)["sets"])
    assert {r.vector_set for r in res if r.tool == "verilator" and r.complete} == sets
    assert {(r.tool, r.vector_set) for r in res} == {
        (t, s) for t in ("verilator", "icarus", "ghdl") for s in sets}


@pytest.mark.parametrize("n", [1, 2])
def test_shared_datapath_on_an_overflowing_design(n: int, tmp_path: Path) -> None:
    for t in ("verilator", "iverilog", "vvp", "ghdl", "make", "g++"):
        need_tool(t)
    pipe = shared(n, NARROW)
    write_stress_vectors(pipe, tmp_path / "v")
    counts = read_meta(tmp_path / "v")["sets"]["stress"]["overflow_counts"]
    ovf = {c.ovf.value for c in pipe.netlist.cells if c.name in counts}
    assert ovf == {"wrap", "saturate"}
    res = verify(pipe, ["verilog", "vhdl"], tmp_path / "v")
    assert {(r.tool, r.passed, r.steps) for r in res} == {  # the slow ones: 2,000 steps
        ("verilator", True, 20000), ("icarus", True, 2000), ("ghdl", True, 2000)}
    first = [int(ln.split()[4], 16) for ln in
             (tmp_path / "v" / "stress.txt").read_text().splitlines()[:2000]]
    assert bin(first[-1]).count("1") >= 5  # those steps already drive 5+ nodes to overflow


@pytest.mark.parametrize("n", [1, 2])
def test_shared_verilog_is_lint_clean_and_states_its_units(n: int, tmp_path: Path) -> None:
    need_tool("verilator")
    pipe = shared(n)
    files = render_target(pipe.netlist, pipe.target_options, "verilog")
    top = files["fxpb_top.v"].decode()
    assert f"Resource-shared fixed-point datapath ({n} multiplier unit" in top
    (tmp_path / "fxpb_top.v").write_text(top)
    r = subprocess.run(["verilator", "--lint-only", "-Wall", str(tmp_path / "fxpb_top.v")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and not (r.stdout + r.stderr).strip(), r.stdout + r.stderr


def test_shared_dsp48e_estimate_equals_yosys_and_trade_off_cli() -> None:
    y = find_yosys()
    if y is None:
        if IN_CI:
            pytest.fail("yosys not installed (CI must install it: see .ci/run)")
        pytest.skip("yosys not installed")
    for n in (1, 2):  # cached: the trade-off below reads these two from the cache
        pipe = shared(n)
        rep = hw_report(pipe.netlist, pipe.target_options, y)
        assert rep.dsp48e == rep.netlist_dsp48e and rep.units == n
    r = CliRunner().invoke(cli, ["hw-report", "--trade-off", "--json"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)["trade_off"]
    assert [row["units_requested"] for row in rows] == [1, 2, 4, 8, 0]
    assert rows[-1]["units"] == 0 and rows[0]["dsp48e"] < rows[-1]["dsp48e"]
    for row in rows:
        assert {"dsp48e", "lut", "ff", "latency_cycles", "control_rate_hz",
                "axes_per_datapath", "copies_in_lx30"} <= set(row)
        assert row["axes_per_datapath"] == 800 // row["latency_cycles"]
