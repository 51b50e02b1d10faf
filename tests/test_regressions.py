"""Regressions: designs the tool accepted and the generated code got wrong (each fixed at its
root), and the newcomer reports on the configuration and the main job."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli
from fxp_bilateral.load import load_config
from fxp_bilateral.params import Sensors
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.targets.c import WIDE_BITS
from fxp_bilateral.targets.verify import verify
from fxp_bilateral.targets.writer import render_target

from .conftest import need_ap_types, need_tool
from .helpers import write_stress_vectors

ROOT = Path(__file__).resolve().parents[1]


def with_nodes(nodes: dict[str, Any]) -> Pipeline:
    """The committed default design with some nodes retyped."""
    base = load_config(None)
    types = {**base.types, "nodes": {**base.types["nodes"], **nodes}}
    return Pipeline(dataclasses.replace(base, types=types, source="regression"))


def c_on_stress(pipe: Pipeline, tmp_path: Path) -> None:
    need_tool("gcc")
    write_stress_vectors(pipe, tmp_path / "v")
    res = verify(pipe, ["c"], tmp_path / "v", sanitize=True)
    assert [(r.tool, r.passed) for r in res] == [("gcc", True), ("gcc-sanitize", True)], \
        [r.message for r in res]


def test_c_with_128_bit_cells_that_cannot_overflow(tmp_path: Path) -> None:
    """Was: error: 'fxpb_q128' defined but not used [-Werror=unused-function] (the helpers
    are now per step: only those the cells call are emitted)."""
    pipe = with_nodes({"f_m": "<±64,4>", "f_s": "<±64,4>"})
    wide = [c for c in pipe.netlist.cells if c.work_bits > WIDE_BITS]
    assert wide and not any(c.can_overflow for c in wide)
    c = render_target(pipe.netlist, pipe.target_options, "c")["fxpb_controller.c"].decode()
    assert "fxpb_floor128(" in c and "fxpb_sat128" not in c and "fxpb_wrap128" not in c
    c_on_stress(pipe, tmp_path)


def test_c_with_an_unsigned_64_bit_node(tmp_path: Path) -> None:
    """Was: ValueError: literal 18446744073709551615 does not fit int64_t (a traceback)."""
    pipe = with_nodes({"r_m": "<+64,40>"})
    c = render_target(pipe.netlist, pipe.target_options, "c")["fxpb_controller.c"].decode()
    assert "UINT64_C(18446744073709551615)" in c
    c_on_stress(pipe, tmp_path)


def test_c_with_an_unsigned_63_bit_wrapping_node(tmp_path: Path) -> None:
    """Was: wrong DAC codes from the first step (UBSan: shift of 1 by 63 in int64_t)."""
    pipe = with_nodes({"r_m": {"type": "<+63,40>", "overflow": "wrap"}})
    assert pipe.netlist.cell("r_m").work_bits > WIDE_BITS  # computed in __int128
    c_on_stress(pipe, tmp_path)


def test_hls_testbench_reads_32_bit_codes(tmp_path: Path) -> None:
    """Was: every line "malformed line 1" (1 << 31 in int)."""
    need_tool("g++")
    ap = need_ap_types()
    base = load_config(None)
    params = dataclasses.replace(base.params, sensors=Sensors(adc_bits=32, dac_bits=16))
    from fxp_bilateral.fixedpoint.tables import default_rules_table

    pipe = Pipeline(dataclasses.replace(base, params=params, types=default_rules_table()))
    write_stress_vectors(pipe, tmp_path / "v")
    assert "-2147483648" in (tmp_path / "v" / "stress.txt").read_text()
    res = verify(pipe, ["hls"], tmp_path / "v", ap_types=ap)
    assert [(r.tool, r.passed, r.steps) for r in res] == [("g++", True, 20000)], \
        [r.message for r in res]


def test_a_types_table_overrides_the_default_rules_key_by_key(tmp_path: Path) -> None:
    """Was: [types.default] wl = 20 alone dropped the 32-bit states (62,003 overflows)."""
    f = tmp_path / "wl20.toml"
    f.write_text("[types.default]\nwl = 20\n")
    cfg = load_config(f)
    assert cfg.types["default"]["wl"] == 20 and cfg.types["default"]["const_wl"] == 18
    assert cfg.types["nodes"]["v_m"] == {"wl": 32}
    d = Pipeline(cfg).design
    assert d.fx("v_m").wl == 32 and d.fx("ev_m").wl == 20
    r = CliRunner().invoke(cli, ["simulate", "--engine", "fixed", "--json", "--config", str(f)])
    assert r.exit_code == 0, r.output
    scen = json.loads(r.stdout)["scenarios"]
    assert all(m["overflow_count"] == 0 for m in scen.values())


def test_flow_judges_a_failing_design_exit_3_outputs_marked(tmp_path: Path) -> None:
    """Was: wl = 12 gave 1,250,960 overflows and 8,088 ADC LSB, exit 0 without a word."""
    f = tmp_path / "wl12.toml"
    f.write_text("[types.default]\nwl = 12\n")
    out = tmp_path / "build"
    r = CliRunner().invoke(cli, ["flow", "--config", str(f), "--out", str(out)])
    assert r.exit_code == 3, r.output
    assert "design FAILS the tolerance" in r.stdout and "FAILING design" in r.stdout
    v = json.loads((out / "verdict.json").read_text())
    assert v["ok"] is False and v["failures"] and v["tolerance"] == {
        "adc": 2.0, "dac": 8.0, "overflow": 0, "figures": 0.0, "beyond": 0.0}
    assert "FAILS" in (out / "summary.txt").read_text()
    assert (out / "generated" / "c" / "fxpb_controller.c").is_file()  # written for inspection
    # a tolerance wide enough: the same design passes
    r = CliRunner().invoke(cli, ["flow", "--config", str(f), "--out", str(out), "--tolerance",
                                 "adc=1e6,dac=1e6,overflow=1e9"])
    assert r.exit_code == 0, r.output
    assert json.loads((out / "verdict.json").read_text())["ok"] is True


def test_generate_and_vectors_never_write_the_committed_folders(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Was: generate defaulted to --out generated and overwrote the committed folder."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "generated").mkdir()
    (tmp_path / "generated" / "mine.txt").write_text("keep")
    r = CliRunner().invoke(cli, ["generate", "c"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "build" / "generated" / "c" / "fxpb_controller.c").is_file()
    assert [p.name for p in (tmp_path / "generated").iterdir()] == ["mine.txt"]
    r = CliRunner().invoke(cli, ["vectors", "--scenario", "free"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "build" / "vectors" / "free.txt").is_file()
    assert not (tmp_path / "vectors").exists()
    # build/ was made by the tool: the main job may replace it as a whole
    assert (tmp_path / "build" / ".fxp-bilateral").is_file()


def test_flow_verify_checks_every_tool_before_any_work(tmp_path: Path) -> None:
    """Was: the missing ap_fixed headers were found after 8 s of work."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    env = {**os.environ, "PATH": str(bin_dir), "FXP_AP_TYPES": ""}
    out = tmp_path / "build"
    r = CliRunner(env=env).invoke(cli, ["flow", "--verify", "--out", str(out)])
    assert r.exit_code == 2 and "not found" in r.stderr, r.output
    assert "float reference" not in r.stderr  # no stage ran
    assert not out.exists()


def test_reference_doc_defines_every_json_key_and_column() -> None:
    """docs/reference.md (shipped in the wheel) defines the keys the commands write."""
    doc = (ROOT / "docs" / "reference.md").read_text()
    keys = ["pos_err_rms_um", "force_err_contact_rms_mN", "peak_fm_N", "saturated_steps",
            "overflow_count", "pos_diff_max_lsb", "fm_diff_max_lsb", "fs_diff_rms_lsb",
            "overflow_by_node", "margin", "ovf", "logic_depth", "latency_cycles",
            "product_register_ff", "control_rate_hz", "x_m_m", "v_s_m_per_s", "set_steps"]
    for k in keys:
        assert f"`{k}`" in doc or k in doc, k
    assert "SPEC" not in doc
    readme = (ROOT / "README.md").read_text()
    assert "docs/reference.md" in readme
    r = CliRunner().invoke(cli, ["--help"])
    assert "docs/reference.md" in r.stdout


def _found_by_the_graph_fuzzer(dsp: int) -> Pipeline:
    """The random-graph fuzzer's minimal cases: an unread input, constant, register and
    cell, no primed register, no clamp, and a product whose exact word (14 bits: it must hold
    the 13-bit rounding shift) is wider than its operands' product (8 × 3 bits)."""
    from fxp_bilateral.config import Config
    from fxp_bilateral.controllers import GraphBuilder, Op
    from fxp_bilateral.params import Params

    b = GraphBuilder()
    b.input("in_a", 16)
    b.input("in_b", 16)  # read by nothing
    b.const("k0", 1.0)
    b.const("k1", 0.03125)
    b.const("k2", 3.0)  # read by nothing
    b.delay("r0", "n0")  # read by nothing
    b.op("n0", Op.ADD, "in_a", "in_a")
    b.op("n1", Op.SUB, "n0", "in_a")  # read by nothing: still quantizes and flags
    b.output("out0", Op.MUL, "k0", "n0", bits=16)
    b.output("out1", Op.MUL, "k1", "n0", bits=16)
    t = {"round": "truncate", "overflow": "saturate"}
    types = {"default": {"const_wl": 8},
             "nodes": {"n0": {**t, "type": "<+2,0>"}, "n1": {**t, "type": "<±6,3>"},
                       "out0": t, "out1": t}}
    p = Params()
    p = dataclasses.replace(p, hardware=dataclasses.replace(p.hardware, dsp=dsp))
    return Pipeline(Config(params=p, types=types), graph=b.build(["out0", "out1"]))


@pytest.mark.parametrize("dsp", [0, 1])
def test_unread_nodes_and_wide_exact_products_on_every_target(dsp: int,
                                                              tmp_path: Path) -> None:
    """Were: gcc -Werror on an unused parameter / set-but-unused local, Verilator -Wall on
    an unused port, constant, register and 'primed' bit, and a shared unit's product read
    out of range (up_u0[13:0] of an 11-bit register)."""
    from .helpers import stress_codes
    from .test_fuzz import check_targets, model_outputs

    for t in ("gcc", "g++", "verilator", "iverilog", "vvp", "ghdl"):
        need_tool(t)
    need_ap_types()
    pipe = _found_by_the_graph_fuzzer(dsp)
    assert {"in_b", "k2", "r0", "n1"} <= pipe.netlist.unread and not pipe.netlist.has_primed
    vs = model_outputs(pipe, stress_codes(1000).astype("int64"))
    check_targets(pipe, vs, ["c", "hls", "verilog", "vhdl"], tmp_path)


def test_a_vector_line_holds_every_input_and_output_code() -> None:
    """Was: a vector line wrote two input and two output codes whatever the graph had (a
    graph built in code with 3 outputs lost its third; the wide-word batch of
    test_primitives found it)."""
    import numpy as np

    from fxp_bilateral.targets.vector_set import VectorSet

    vs = VectorSet("x", "stress", np.array([[1, -2, 3]]), np.array([[4, -5, 6, 7]]),
                   np.array([0, -1]), np.array([1, 0]))
    assert vs.text() == "1 -2 3 4 -5 6 7 1\n"


def test_missing_ap_types_names_a_fix_every_command_has(monkeypatch: pytest.MonkeyPatch) -> None:
    """Was: 'flow --verify' without the ap_fixed headers said 'pass --ap-types DIR', an
    option only 'verify' has; FXP_AP_TYPES works for every command."""
    from fxp_bilateral import toolchain
    from fxp_bilateral.errors import UserError

    monkeypatch.setattr(toolchain, "locate_ap_types", lambda explicit=None: None)
    with pytest.raises(UserError) as e:
        toolchain.require_ap_types()
    msg = str(e.value)
    assert "FXP_AP_TYPES=DIR" in msg and "(verify: --ap-types DIR)" in msg
    assert "\n" not in msg


def test_an_output_under_a_file_says_the_file_is_in_the_way(tmp_path: Path) -> None:
    """Was: '--out dof3.toml/sub' said folder dof3.toml 'does not exist' (it is a file)."""
    from fxp_bilateral.errors import UserError
    from fxp_bilateral.fileio import check_writable

    f = tmp_path / "dof3.toml"
    f.write_text("")
    with pytest.raises(UserError, match="dof3.toml is a file, not a folder"):
        check_writable(f / "sub" / "o.toml", force=False)
    with pytest.raises(UserError, match="does not exist; create it first"):
        check_writable(tmp_path / "nope" / "o.toml", force=False)


def test_an_unknown_operand_or_op_names_the_near_one() -> None:
    """Was: 'unknown operand eror' offered nothing; Op.SGN was a bare AttributeError."""
    from fxp_bilateral.model.builder import GraphBuilder
    from fxp_bilateral.model.graph import GraphError, Op

    b = GraphBuilder()
    b.input("error", 16)
    b.input("w", 16)
    b.output("y", Op.ADD, "eror", "w", bits=16)
    b.output("z", Op.SUB, "error", "w", bits=16)
    with pytest.raises(GraphError, match="unknown operand eror; did you mean error"):
        b.build(["y", "z"])
    with pytest.raises(AttributeError, match="Op has no member 'SGN'; the ops are: .*SIGN"):
        _ = Op.SGN  # type: ignore[attr-defined]


def test_the_closing_hint_is_a_command_the_user_can_run(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """Was: the printed 'fxp-bilateral verify …' assumed an activated venv after
    '.venv/bin/fxp-bilateral flow'."""
    import shutil
    import sys

    from fxp_bilateral.cli.options import program

    monkeypatch.setattr(sys, "argv", [".venv/bin/fxp-bilateral", "flow"])
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert program() == ".venv/bin/fxp-bilateral"
    monkeypatch.setattr(shutil, "which", lambda name: str(Path(".venv/bin/fxp-bilateral")))
    assert program() == "fxp-bilateral"
    monkeypatch.setattr(sys, "argv", ["/usr/bin/something-else"])
    assert program() == "fxp-bilateral"


def test_operating_times_in_json_carry_no_float_noise() -> None:
    """Was: analysis.json gave t_s: 0.7500000000000001 ((k + 1)·Ts in binary)."""
    from fxp_bilateral.analysis.arm import Pose

    t = (37499 + 1) * 2e-5
    assert t != 0.75  # the noise itself
    pose = Pose("hard", t, (0.0, 0.0), (0.0, 0.0), 1.0, 1.0, 0.0, 300.0, 4.0, 0.0, 0.0)
    assert json.dumps(pose.to_json()["t_s"]) == "0.75"


def test_the_stiffness_map_of_a_graph_without_force_estimates_says_as_built() -> None:
    """Was: analyze's stiffness-map header said 'observer, delay 0' for a controller with no
    force estimates (the PD example), which the figures call 'as built'."""
    from fxp_bilateral import api
    from fxp_bilateral.analysis.report import format_analysis

    pd = str(Path(__file__).resolve().parents[1] / "docs" / "examples" / "pd_controller.py")
    a = api.analyze(api.load(controller=pd))
    assert "ideal" not in a.twoports  # the case itself
    text = format_analysis(a)
    assert "as built, delay 0" in text and "observer, delay" not in text


def test_the_analysis_says_it_leaves_the_plants_friction_out() -> None:
    """Was: the analysis linearized without the plant's Coulomb friction and said nothing
    (a loop it called unstable settled in the simulation)."""
    import types

    from fxp_bilateral import api
    from fxp_bilateral.analysis.report import format_analysis
    from fxp_bilateral.load import config_from_dict
    from fxp_bilateral.report_html import _analysis_section

    a = api.analyze(Pipeline(config_from_dict({"plant": {"f_coulomb": 0.05}})), narrow_wl=None)
    data = a.to_json()
    assert data["plant_coulomb_friction_N"] == 0.05 and data["coulomb_friction_modelled"] is False
    assert "Coulomb friction (f_coulomb = 0.05 N per motor) is not in the linear model" in \
        format_analysis(a)
    sec = _analysis_section(types.SimpleNamespace(analysis=a, analyses=(a,), notes=()),  # type: ignore[arg-type]
                            Path("."))
    assert any("is not in the linear model" in t for t in sec.text)
    plain = api.analyze(Pipeline(), narrow_wl=None)
    assert "Coulomb" not in format_analysis(plain)


def test_a_written_config_names_the_users_module_from_its_own_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """optimize --out, ranges --out and config init wrote a config with the controller
    module relative to the working directory, while a config's module is read from the
    config's folder: the printed next step (flow --config that file) then failed with
    "file … not found". Each written config now loads again, from anywhere."""
    from fxp_bilateral.config import config_to_toml
    from fxp_bilateral.pipeline import open_pipeline
    from fxp_bilateral.stages.explore import Optimization

    repo = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(repo)
    out = tmp_path / "deep" / "sub"
    out.mkdir(parents=True)
    pipe = open_pipeline("docs/examples/dof3.toml")  # its module beside it, relative
    before = config_to_toml(pipe.cfg)
    assert 'name = "docs/examples/dof3_switching.py:build"' in before  # as loaded: cwd
    Optimization(None, pipe.cfg, "h").write_config(out / "opt.toml")  # type: ignore[arg-type]
    r = CliRunner().invoke(cli, ["config", "init", str(out / "init.toml"), "--controller",
                                 "docs/examples/pd_controller.py"])
    assert r.exit_code == 0, r.output
    monkeypatch.chdir(tmp_path)  # somewhere else entirely
    for f, graph_of in (("opt.toml", pipe.graph), ("init.toml", None)):
        again = open_pipeline(out / f)
        assert again.cfg.params.controller.name.endswith(".py:build") or \
            again.cfg.params.controller.name.endswith(".py")
        if graph_of is not None:
            assert again.graph == graph_of
