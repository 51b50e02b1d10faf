"""The FPGA target: Verilog and VHDL simulated bit-exact with the real simulators.

Verilator runs every step of every vector set of the default design; Icarus and GHDL the
stress set and the first 20,000 steps of each scenario. Two other designs (overflowing
truncate/wrap/half-up nodes; intermediates wider than 64 bits) run their stress sets in all
three. Each testbench is shown failing on a corrupted DAC code and a corrupted flag; the
netlist's DSP48E estimate is held against Yosys. (Place and route, the 7-series report,
gate-level simulation, ghdl --synth and the metavalue checks: test_hardware.py.)
"""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli
from fxp_bilateral.fixedpoint.design import resolve_design
from fxp_bilateral.load import load_config
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Op
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.netlist.schedule import schedule
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.base import Testbench
from fxp_bilateral.targets.hw_report import find_yosys, hw_report
from fxp_bilateral.targets.registry import target as target_class
from fxp_bilateral.targets.vectors import read_meta
from fxp_bilateral.targets.verify import required_tools, run_set, verify, write_target
from fxp_bilateral.targets.writer import render_target

from .conftest import IN_CI, VECTORS, need_tool
from .helpers import NARROW, WIDE, write_stress_vectors

HDL = ("verilog", "vhdl")
TOOLS = {"verilog": ("verilator", "iverilog", "vvp", "make", "g++"), "vhdl": ("ghdl",)}
TESTBENCHES = [("verilog", "verilator"), ("verilog", "icarus"), ("vhdl", "ghdl")]


def tools_for(target: str) -> None:
    for t in TOOLS[target]:
        need_tool(t)


@pytest.mark.parametrize("target", HDL)
def test_default_design_is_bit_exact_on_every_committed_vector_set(target: str) -> None:
    tools_for(target)
    res = verify(Pipeline(), [target], VECTORS)
    assert all(r.passed for r in res), [r.message for r in res if not r.passed]
    sets = read_meta(VECTORS)["sets"]
    want = set()
    for tb in target_class(target).testbenches():
        for name, s in sets.items():
            n = s["steps"] if tb.max_steps is None or name == "stress" else tb.max_steps
            if s["kind"] == "directed":  # the event-driven simulators: its first 2,000 steps
                n = s["steps"] if tb.directed_steps is None else min(2_000, s["steps"])
            want.add((tb.name, name, n))
    assert {(r.tool, r.vector_set, r.steps) for r in res} == want
    if target == "verilog":  # every step of every set in at least one simulator
        assert {r.vector_set for r in res if r.tool == "verilator" and r.complete} == set(sets)
    assert all(min(2_000 if sets[r.vector_set]["kind"] == "directed" else 20_000, r.total)
               <= r.steps for r in res)


@pytest.fixture(scope="module")
def hdl_builds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[list[str], Testbench]]:
    """Each HDL testbench of the default design, built once."""
    out: dict[str, tuple[list[str], Testbench]] = {}
    for target in HDL:
        tools_for(target)
    src = tmp_path_factory.mktemp("hdl")
    pipe = Pipeline()
    for target in HDL:
        write_target(pipe, target, src / target)
        tools = required_tools([target])
        for tb in target_class(target).testbenches():
            work = src / f"build-{tb.name}"
            work.mkdir()
            out[tb.name] = (tb.build(src / target, work, tools), tb)
    return out


@pytest.mark.parametrize("tool", [t for _, t in TESTBENCHES])
def test_each_hdl_testbench_fails_on_a_corrupted_dac_code_and_flag(
        tool: str, hdl_builds: dict[str, tuple[list[str], Testbench]],
        corrupted: dict[str, Path], tmp_path: Path) -> None:
    cmd, tb = hdl_builds[tool]
    target = "vhdl" if tool == "ghdl" else "verilog"
    good = run_set(cmd, tb, target, "stress", VECTORS / "stress.txt", 20000, 1300)
    assert good.passed and good.steps == 1300, good.message
    for kind, signal in (("dac", "dac_s"), ("flag", "flags")):
        r = subprocess.run([*cmd, *tb.run_args(corrupted[kind], 1300)],
                           capture_output=True, text=True, timeout=600)
        out = r.stdout + r.stderr
        assert r.returncode == 1, out
        assert "FAIL" in out and "step 1234" in out and signal in out, out
    r = subprocess.run([*cmd, *tb.run_args(corrupted["malformed"], None)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "malformed line 11" in r.stdout + r.stderr
    r = subprocess.run([*cmd, *tb.run_args(tmp_path / "missing.txt", None)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "cannot open" in r.stdout + r.stderr


@pytest.fixture(scope="module", params=["narrow", "wide"])
def other_design(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
                 ) -> tuple[str, Pipeline, Path]:
    table = {"narrow": NARROW, "wide": WIDE}[request.param]
    pipe = Pipeline(dataclasses.replace(load_config(None), types=table, source=request.param))
    vec = tmp_path_factory.mktemp(request.param) / "vectors"
    write_stress_vectors(pipe, vec)
    return request.param, pipe, vec


def test_other_designs_are_bit_exact_in_all_three_simulators(
        other_design: tuple[str, Pipeline, Path]) -> None:
    """Overflowing truncate/wrap/half-up nodes with changing sticky flags; intermediates of
    79 bits (no 64-bit ceiling in the HDL)."""
    for t in HDL:
        tools_for(t)
    name, pipe, vec = other_design
    if name == "narrow":
        counts = read_meta(vec)["sets"]["stress"]["overflow_counts"]
        assert len(counts) >= 5
        rnd = {c.rnd.value for c in pipe.netlist.cells if c.name in counts}
        ovf = {c.ovf.value for c in pipe.netlist.cells if c.name in counts}
        assert {"truncate", "half-up"} <= rnd and {"wrap", "saturate"} <= ovf
    else:
        assert max(c.exact.width for c in pipe.netlist.cells) > 64
        assert pipe.netlist.max_work_bits > 64
    res = verify(pipe, list(HDL), vec)
    assert {(r.tool, r.steps) for r in res} == {("verilator", 20000), ("icarus", 20000),
                                               ("ghdl", 20000)}
    assert all(r.passed for r in res), [r.message for r in res if not r.passed]


def test_verilog_is_lint_clean_under_verilator_wall(other_design: tuple[str, Pipeline, Path],
                                                    tmp_path: Path) -> None:
    need_tool("verilator")
    for pipe in (Pipeline(), other_design[1]):
        files = render_target(pipe.netlist, pipe.target_options, "verilog")
        top = tmp_path / "fxpb_top.v"
        top.write_bytes(files["fxpb_top.v"])
        r = subprocess.run(["verilator", "--lint-only", "-Wall", str(top)], capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0 and not (r.stdout + r.stderr).strip(), r.stdout + r.stderr


def test_vhdl_top_is_what_the_ip_integration_node_accepts(
        other_design: tuple[str, Pipeline, Path], tmp_path: Path) -> None:
    """Ports only std_logic / std_logic_vector of at most 64 bits, one clock, VHDL-93,
    numeric_std only, ASCII only; an integration note naming every port and the latency."""
    need_tool("ghdl")
    for pipe in (Pipeline(), other_design[1]):
        files = render_target(pipe.netlist, pipe.target_options, "vhdl")
        text = files["fxpb_top.vhd"].decode("ascii")  # ASCII only (VHDL-93 is Latin-1)
        entity = text[text.index("entity fxpb_top is"):text.index("end entity fxpb_top;")]
        ports = re.findall(r"^\s+(\w+)\s*:\s*(in|out)\s+([^;]+?)\s*;?\s*--", entity, re.M)
        assert [p[0] for p in ports[:4]] == ["clk", "reset", "enable", "start"]
        for name, _, typ in ports:
            m = re.fullmatch(r"std_logic_vector\((\d+) downto 0\)", typ)
            assert typ == "std_logic" or (m and int(m.group(1)) + 1 <= 64), (name, typ)
        assert re.findall(r"^use .*;", text, re.M) == ["use ieee.std_logic_1164.all;",
                                                     "use ieee.numeric_std.all;"]
        (tmp_path / "fxpb_top.vhd").write_bytes(files["fxpb_top.vhd"])
        r = subprocess.run(["ghdl", "-s", "--std=93", f"--workdir={tmp_path}",
                            str(tmp_path / "fxpb_top.vhd")], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        note = files["INTEGRATION.md"].decode()
        lat = schedule(pipe.netlist, pipe.target_options.max_levels).latency
        assert f"Latency**: {lat} enabled cycles" in note
        for name, _, _ in ports:
            assert f"`{name}`" in note


def test_hdl_files_state_the_latency_and_are_deterministic() -> None:
    a, b = Pipeline(), Pipeline()
    for t in HDL:
        fa = render_target(a.netlist, a.target_options, t)
        assert fa == render_target(b.netlist, b.target_options, t)
        top = fa["fxpb_top.v" if t == "verilog" else "fxpb_top.vhd"].decode()
        assert "latency L = 26 cycles" in top and a.netlist.design_hash in top
        assert "/tmp" not in top and "/work" not in top


def test_schedule_of_a_small_graph() -> None:
    """y = round(k·x) + x, z = k·y: a product takes a stage and is registered; its rounding
    and the addition chain in the next stage; the second product follows."""
    b = GraphBuilder()
    b.input("x", 16)
    b.const("k", 3.0)
    b.op("p", Op.MUL, "k", "x")
    b.op("y", Op.ADD, "p", "x")
    b.output("z", Op.MUL, "k", "y", bits=16)
    g = b.build(("z",))
    d = resolve_design(g, {"nodes": {"p": "<±24,20>", "y": "<±24,20>", "z": "<±16,16>",
                                     "k": "<±8,3>"}}, "t")
    s = schedule(lower(d), max_levels=6)
    assert (s.slots["p"].product_stage, s.slots["p"].stage) == (1, 2)
    assert s.slots["y"].stage == 2  # chained after p's rounding in the same stage
    assert (s.slots["z"].product_stage, s.slots["z"].stage) == (3, 4)
    assert (s.stages, s.latency) == (4, 5)
    tight = schedule(lower(d), max_levels=2)  # y's addition + saturation no longer fit
    assert tight.slots["y"].stage == 3 and tight.latency == 6


@pytest.mark.parametrize("design", ["default", "narrow", "wide"])
def test_netlist_dsp48e_estimate_equals_yosys(design: str) -> None:
    y = find_yosys()
    if y is None:
        if IN_CI:
            pytest.fail("yosys not installed (CI must install it: see .ci/run)")
        pytest.skip("yosys not installed")
    table = {"default": None, "narrow": NARROW, "wide": WIDE}[design]
    cfg = load_config(None) if table is None else dataclasses.replace(
        load_config(None), types=table, source=design)
    pipe = Pipeline(cfg)
    rep = hw_report(pipe.netlist, pipe.target_options, y, cache=False)  # Yosys itself
    assert rep.dsp48e == rep.netlist_dsp48e
    assert rep.lut > 0 and rep.ff > 0 and rep.carry4 > 0 and rep.logic_depth > 0
    assert rep.family == "xc5v" and rep.dsp_packed == 0  # Yosys packs no DSP48E register
    assert 0 < rep.inv < rep.lut and rep.lut_without_inv == rep.lut - rep.inv
    nl = pipe.netlist
    names = {*(c.name for c in nl.cells), *(r.name for r in nl.registers),
             *(i.name for i in nl.inputs), *(k.name for k in nl.consts)}
    assert rep.critical_path and set(rep.critical_path) <= names
    if design == "default":
        assert rep.dsp48e == 25 and rep.latency_cycles == 26


def test_hw_report_cli_json_keys() -> None:
    if find_yosys() is None:
        if IN_CI:
            pytest.fail("yosys not installed (CI must install it: see .ci/run)")
        pytest.skip("yosys not installed")
    r = CliRunner().invoke(cli, ["hw-report", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert {"dsp48e", "lut", "ff", "latency_cycles", "logic_depth", "carry4", "srl",
            "control_rate_hz", "tool", "inv", "lut_without_inv", "family", "dsp_cell",
            "critical_path", "path_model_levels", "dsp_packed", "fits_lx30"} <= set(d)
    assert d["family"] == "xc5v" and d["dsp_cell"] == "DSP48E" and d["part"] == "XC5VLX30"
    assert d["control_rate_hz"] == 40e6 / d["latency_cycles"]
    assert "not an ISE or Vivado result" in d["note"]
