"""Constants per axis: a device whose axes differ in a value the controller's model follows
(a motor's mass) runs one datapath whose changed constants are per-axis constants — a small
ROM indexed by the axis in the HDL, arrays indexed by the axis in C and HLS C++ — and every
axis computes with its own values on every engine and target."""

from __future__ import annotations

import copy
import dataclasses
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fxp_bilateral.engines.reference import fixed_run
from fxp_bilateral.engines.sim import open_loop
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import config_from_dict
from fxp_bilateral.model.axes import AxisMismatch, at_axis, merge_axes
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, Node, Op
from fxp_bilateral.netlist import ir_python
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.stages.simulation import simulate
from fxp_bilateral.targets.registry import target
from fxp_bilateral.targets.vectors import VectorSet
from fxp_bilateral.targets.verify import required_tools, run_set, write_target

from .conftest import need_ap_types, need_tool
from .helpers import stress_codes
from .test_axes import _axis_doc, _doc, same_as_singles
from .test_bad_input import AXIS_TABLE, exe

#: the slave's mass on each axis; the controller's model follows it (no m_s_nom)
M_S = [0.035, 0.05, 0.03]
N = len(M_S)


def _mass_doc(**extra: Any) -> dict[str, Any]:
    doc = _doc(N)
    doc["plant"] = {"m_s": list(M_S)}
    doc.update(extra)
    return doc


def _pipe(doc: dict[str, Any]) -> Pipeline:
    return Pipeline(config_from_dict(copy.deepcopy(doc), "axes.toml"))


def _tiny(gain: float, table: tuple[float, ...] = (0.0, 1.0, 3.0)) -> Graph:
    b = GraphBuilder()
    b.input("pos_m", 16, "in")
    b.input("pos_s", 16, "in")
    b.const("k", gain, "a gain")
    b.op("e", Op.SUB, "pos_m", "pos_s")
    b.op("f", Op.MUL, "k", "e")
    b.lut("t", "e", list(table), x_min=0.0, x_max=2.0)
    b.output("dac_m", Op.ADD, "f", "t", bits=16)
    b.output("dac_s", Op.NEG, "f", bits=16)
    return b.build(["dac_m", "dac_s"])


def test_merging_axes_makes_a_changed_constant_per_axis() -> None:
    g0, g1, g2 = _tiny(2.0), _tiny(3.0), _tiny(2.0)
    assert merge_axes([g0, _tiny(2.0)]) is g0  # equal on every axis: one graph as it was
    m = merge_axes([g0, g1, g2])
    assert [n.name for n in m.per_axis] == ["k"]
    assert m["k"].value == 2.0 and m["k"].axis_values == (2.0, 3.0, 2.0)
    assert at_axis(m, 1) == g1 and at_axis(m, 2) == g0 and at_axis(m, 0) == g0
    with pytest.raises(IndexError):
        at_axis(m, 3)
    with pytest.raises(AxisMismatch, match=r"node t_tab \(its table.s entries\)"):
        merge_axes([g0, _tiny(2.0, (0.0, 1.0, 4.0))])
    with pytest.raises(ValueError, match="axis_values"):
        Node("k", Op.CONST, value=1.0, axis_values=(2.0, 1.0))


def test_each_axis_runs_its_own_constants_as_its_single_axis_config() -> None:
    """Axis k of the device has exactly the metrics of the single-axis config of axis k's
    values, on the float reference and the bit-accurate engine (the explicit types make the
    designs one), and the per-axis constants are the ones the masses change."""
    doc = _mass_doc()
    many = _pipe(doc)
    assert {n.name for n in many.graph.per_axis} == {"gm_s", "hm_s"}
    singles = [_pipe(_axis_doc(doc, k)) for k in range(N)]
    for k, one in enumerate(singles):
        assert at_axis(many.graph, k) == one.graph
    for engine in ("float", "fixed"):
        same_as_singles(many, singles, engine)
    tap = [t.metrics["pos_err_rms_um"] for t in simulate(many, "tap", "fixed").axes["tap"]]
    assert len(set(tap)) == N  # the masses differ, and so do the axes


def test_the_engines_and_the_reference_agree_per_axis() -> None:
    """On each axis's stress codes, the compiled engine, the netlist's own evaluator and the
    node-by-node reference (which recomputes from the graph at the axis) give the same DAC
    codes, integer by integer; axis 1 differs from axis 0's constants."""
    pipe = _pipe(_mass_doc())
    codes = stress_codes(1500, seed=5)
    out, *_ = open_loop(pipe.design, [codes] * N, axes=range(N))
    rows = [(int(a), int(b)) for a, b in codes]
    for k in range(N):
        ref, _ = fixed_run(pipe.design.at_axis(k), rows)
        assert np.array_equal(np.array(ref, dtype=np.int64).reshape(out[k].shape), out[k])
        got, _ = ir_python.run(pipe.netlist, rows, axis=k)
        assert np.array_equal(np.array(got), out[k])
    assert not np.array_equal(out[0], out[1]) and not np.array_equal(out[0], out[2])


def test_the_design_keeps_one_type_and_reports_every_axis() -> None:
    from fxp_bilateral.stages.design_report import design_of, format_design

    pipe = _pipe(_mass_doc(types={"default": {"wl": 24, "const_wl": 18}}))
    d = pipe.design
    # the type holds every axis's value (12.5 on axis 1 needs the IWL 8.75 has too)
    assert d.fx("gm_s").iwl == 5  # 7.5 alone would take IWL 4
    assert d.axis_const_raw["gm_s"] == (71680, 102400, 61440)
    k = next(k for k in pipe.netlist.consts if k.name == "gm_s")
    assert k.raws == (71680, 102400, 61440) and k.raw_at(1) == 102400
    rep = design_of(pipe)
    rows = [c for c in rep.constants if c.name == "gm_s"]
    assert [(c.axis, c.value) for c in rows] == [(a, 250 * m) for a, m in enumerate(M_S)]
    assert "gm_s (axis 1)" in format_design(rep)
    assert d.hash != _pipe({**_mass_doc(), "plant": {"m_s": [0.035, 0.051, 0.03]}}).design.hash


def test_a_changed_table_is_refused_in_one_line(tmp_path: Path) -> None:
    """A per-axis value that changes a table (not a constant) is refused, naming the node
    and the fix, and the command writes nothing."""
    mod = tmp_path / "ctl.py"
    mod.write_text(AXIS_TABLE)
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[controller]\nname = "{mod}:build"\n[axes]\nn = 2\n'
                   '[plant]\nf_coulomb = [0.05, 0.1]\n')
    out = tmp_path / "fig.png"
    r = subprocess.run([exe(), "simulate", "--config", str(cfg), "--plot", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and r.stdout == "", r.stderr
    assert "at node fr_tab (its table's entries)" in r.stderr
    assert "scale one table by a constant" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


#: per target, how axis 1's entry of the per-axis constant ``name`` is written, to plant
#: axis 0's value there (a datapath that ignored the axis would compute exactly that)
def _plant_axis0(name: str, src: Path, target_name: str, const: str) -> None:
    if target_name in ("c", "hls"):
        path = src / ("fxpb_controller.c" if target_name == "c" else "fxpb_top.cpp")
        text = path.read_text()
        m = re.search(rf"K_{const}\[FXPB_N_AXES\] = \{{ ?(.+?) ?\}};", text)
        assert m is not None, name
        entries = m[1].split(", ")  # an entry holds no ", "
        assert len(entries) == N, entries
        entries[1] = entries[0]
        path.write_text(text[:m.start(1)] + ", ".join(entries) + text[m.end(1):])
        return
    path = src / ("fxpb_top.v" if target_name == "verilog" else "fxpb_top.vhd")
    text = path.read_text()
    sep = "=" if target_name == "verilog" else ":="
    lit = {a: re.search(rf"KA_{const}_{a} .*?{sep} ([^;]+);", text) for a in (0, 1)}
    assert lit[0] is not None and lit[1] is not None, name
    m = lit[1]
    path.write_text(text[:m.start(1)] + lit[0][1] + text[m.end(1):])


def _axes_set(pipe: Pipeline, steps: int) -> VectorSet:
    codes = [stress_codes(steps, seed=11 + k) for k in range(N)]
    out, oc, of, _ = open_loop(pipe.design, codes, axes=range(N))
    per = [VectorSet("axes", "stress", codes[k], out[k], of[k], oc[k]) for k in range(N)]
    return dataclasses.replace(per[0], axes=tuple(per[1:]))


@pytest.mark.parametrize("dsp", [0, 1])
def test_every_target_computes_each_axis_with_its_constants(dsp: int, tmp_path: Path) -> None:
    """C, HLS C++, Verilog (Verilator, Icarus) and VHDL (GHDL) on the parallel datapath, the
    Verilog on the resource-shared one: every testbench passes a set of every axis, and fails
    it once axis 1's entry of a per-axis constant is planted with axis 0's value."""
    names = ["c", "hls", "verilog", "vhdl"] if dsp == 0 else ["verilog"]
    for tool in ("gcc", "g++", "verilator", "iverilog", "ghdl"):
        need_tool(tool)
    need_ap_types()
    pipe = _pipe(_mass_doc(hardware={"dsp": dsp}))
    vs = _axes_set(pipe, 600)
    assert not np.array_equal(vs.dac, vs.axes[0].dac)
    good = tmp_path / "good.txt"
    good.write_text(vs.text())
    tools = required_tools(names)
    for name in names:
        for planted in (False, True):
            src = tmp_path / f"{name}-{planted}"
            write_target(pipe, name, src)
            if planted:
                _plant_axis0(name, src, name, "gm_s")
            for tb in target(name).testbenches():
                work = tmp_path / f"build-{name}-{tb.name}-{planted}"
                work.mkdir()
                r = run_set(tb.build(src, work, tools), tb, name, vs.name, good, vs.steps,
                            None)
                assert r.passed != planted, f"{name}/{tb.name} planted={planted}: {r.message}"
                if planted:
                    assert "FAIL" in r.message and "axis 1" in r.message, r.message


def test_the_c_step_takes_the_axis_and_refuses_another(tmp_path: Path) -> None:
    """The C step names the axis whose constants it uses; an axis out of range returns −1
    and changes nothing."""
    gcc = need_tool("gcc")
    pipe = _pipe(_mass_doc())
    src = tmp_path / "c"
    write_target(pipe, "c", src)
    h = (src / "fxpb_controller.h").read_text()
    assert "int fxpb_step(fxpb_state_t *s, int axis," in h and "gm_s, hm_s differ" in h
    (tmp_path / "main.c").write_text(
        '#include "fxpb_controller.h"\n#include <string.h>\n'
        "int main(void) { fxpb_state_t s, t; int32_t a = 5, b = 7; fxpb_init(&s); t = s;\n"
        f"  if (fxpb_step(&s, {N}, 100, -100, &a, &b) != -1) return 3;\n"
        "  if (fxpb_step(&s, -1, 100, -100, &a, &b) != -1) return 4;\n"
        "  if (a != 5 || b != 7 || memcmp(&s, &t, sizeof s)) return 5;\n"
        "  return fxpb_step(&s, 1, 100, -100, &a, &b) < 0; }\n")
    exe_ = tmp_path / "m"
    subprocess.run([gcc, "-std=c99", "-Wall", "-Werror", "-I", str(src), "-o", str(exe_),
                    str(tmp_path / "main.c"), str(src / "fxpb_controller.c")], check=True)
    assert subprocess.run([str(exe_)]).returncode == 0


def test_built_ins_no_longer_refuse_a_per_axis_mass() -> None:
    """The smc_fc and 4ch built-ins follow a per-axis mass and friction with per-axis
    constants too (before: refused)."""
    doc = _doc(2)
    doc["plant"] = {"m_m": [0.035, 0.04], "f_coulomb": [0.0, 0.05]}
    doc.pop("types")
    for name in ("smc", "4ch", "smc_fc"):
        try:
            pipe = Pipeline(config_from_dict(copy.deepcopy(doc), "axes.toml", controller=name))
            assert pipe.graph.per_axis, name
        except UserError as e:  # pragma: no cover - the failure message is the finding
            pytest.fail(f"{name}: {e}")
    # the friction the compensation assumes, given per axis: its constants per axis
    doc["smc_fc"] = {"F_c": [0.02, 0.05]}
    doc["plant"] = {"f_coulomb": 0.03}
    pipe = Pipeline(config_from_dict(copy.deepcopy(doc), "axes.toml", controller="smc_fc"))
    assert {"F_c", "k_fc"} <= {n.name for n in pipe.graph.per_axis}
    assert pipe.graph["F_c"].axis_values == (0.02, 0.05)


#: a user's PD whose stiffness is given per axis (the builder's list of values)
LIST_PD = """from fxp_bilateral.controllers import GraphBuilder, Op
def build(p):
    b = GraphBuilder()
    b.input("pos_m", p.sensors.adc_bits, "in")
    b.input("pos_s", p.sensors.adc_bits, "in")
    b.const("lsb", p.LSB_x, "m per code")
    b.const("gain", [150.0, 120.0, 90.0], "K per axis [N/m]")
    b.const("per_n", 1.0 / p.LSB_f, "codes per N")
    b.op("x_m", Op.MUL, "lsb", "pos_m")
    b.op("x_s", Op.MUL, "lsb", "pos_s")
    b.op("e", Op.SUB, "x_m", "x_s")
    b.op("f", Op.MUL, "gain", "e")
    b.op("nf", Op.NEG, "f")
    b.output("force_m", Op.MUL, "per_n", "nf", bits=p.sensors.dac_bits)
    b.output("force_s", Op.MUL, "per_n", "f", bits=p.sensors.dac_bits)
    return b.build(["force_m", "force_s"])
"""


def test_the_builder_takes_a_value_per_axis(tmp_path: Path) -> None:
    """``b.const(name, [v0, v1, v2])`` is a per-axis constant: each axis's force is its own
    gain times its error (open loop, integer for integer against the quantized gains), and
    a list whose length is not [axes] n is refused in one line."""
    (tmp_path / "pd.py").write_text(LIST_PD)
    doc = {"controller": {"name": str(tmp_path / "pd.py") + ":build"}, "axes": {"n": 3}}
    pipe = _pipe(doc)
    assert [n.name for n in pipe.graph.per_axis] == ["gain"]
    k = next(c for c in pipe.netlist.consts if c.name == "gain")
    assert k.axis_values == (150.0, 120.0, 90.0) and len(set(k.raws)) == 3
    codes = np.array([[400, -400]] * 3, dtype=np.int32)
    out, *_ = open_loop(pipe.design, [codes] * 3, axes=[0, 1, 2])
    f = [int(o[-1, 1]) for o in out]
    assert f[0] > f[1] > f[2] > 0
    ratio = [x / f[0] for x in f]
    assert abs(ratio[1] - 0.8) < 0.01 and abs(ratio[2] - 0.6) < 0.01
    for n in (1, 2):
        bad = dict(doc, axes={"n": n})
        with pytest.raises(UserError, match=rf"constant gain has 3 values .* \[axes\] n = {n}"):
            _ = _pipe(bad).graph
