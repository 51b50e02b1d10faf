"""Several master–slave axis pairs (``[axes] n``): configuration, the engines batching axes
like designs, worst-axis judging, and each axis equal to its own single-axis run."""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fxp_bilateral.config import MAX_AXES, config_hash, config_to_toml, parse_config
from fxp_bilateral.controllers import controller_info
from fxp_bilateral.errors import UserError
from fxp_bilateral.explore.evaluate import evaluate
from fxp_bilateral.load import config_from_dict, load_config
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.stages.simulation import simulate

from .conftest import need_ap_types, need_tool
from .test_bad_input import exe

N = 3

#: two short scenarios (0.3 s each), a wall and sensor noise: every plant path runs
TAP = [[0.02, "hold"], [0.14, 0.008], [0.08, "hold"], [0.06, 0.0]]


def _doc(n: int = 1, **sc: Any) -> dict[str, Any]:
    """A config document: ``n`` axes, the default design's explicit types (so that every
    config here runs one design), the scenarios ``tap`` (a soft wall, noise) and ``free2``."""
    tap = {"trajectory": TAP, "x_w": 0.005, "K_e": 300.0, "B_e": 1.0, "noise_lsb": 0.6,
           "seed": 7}
    tap.update(sc)
    doc: dict[str, Any] = {
        "scenarios": {"tap": tap, "free2": {"trajectory": [[0.05, "hold"], [0.2, -0.006],
                                                           [0.05, "hold"]]}},
        "types": copy.deepcopy(controller_info("smc").default_types)}
    if n > 1:
        doc["axes"] = {"n": n}
    return doc


def _pipe(doc: dict[str, Any]) -> Pipeline:
    return Pipeline(config_from_dict(copy.deepcopy(doc), "axes.toml"))


def _only(pipe: Pipeline) -> list[Any]:
    return pipe.select("tap") + pipe.select("free2")


def test_one_axis_is_todays_config_byte_for_byte() -> None:
    """``[axes] n = 1`` written out is the committed vectors' config, byte for byte (written
    before axes existed), with the same hash (it heads every generated file and vector)."""
    default = load_config(None)
    explicit = parse_config({"axes": {"n": 1, "plant": "independent"},
                             "types": default.types}, "a.toml")
    assert explicit.params == Params()
    meta = json.loads((Path(__file__).resolve().parents[1] / "vectors" / "meta.json")
                      .read_text())
    assert config_to_toml(explicit) == meta["config"]
    assert "[axes]" not in meta["config"] and "axes" not in meta
    assert config_hash(explicit) == meta["config_hash"] == config_hash(default)


def test_axes_config_round_trips_through_toml() -> None:
    doc = _doc(N, trajectory=[[0.02, "hold"], [0.14, [0.008, 0.004, "hold"]], [0.14, 0.0]],
               x_w=[0.005, "none", 0.003], seed=[1, 2, 3], K_h=[300.0, 250.0, 300.0])
    doc["plant"] = {"m_s": [0.035, 0.05, 0.03]}
    doc["controller"] = {"m_s_nom": 0.035, "m_m_nom": [0.035, 0.04, 0.045]}
    doc["smc_fc"] = {"F_c": [0.0, 0.01, 0.02]}
    cfg = config_from_dict(doc, "axes.toml")
    text = config_to_toml(cfg)
    assert "[axes]\nn = 3" in text
    assert "m_s = [0.035, 0.05, 0.03]" in text
    assert "m_m_nom = [0.035, 0.04, 0.045]" in text and "m_s_nom = 0.035" in text
    assert 'x_w = [0.005, "none", 0.003]' in text
    assert '[0.14, [0.008, 0.004, "hold"]]' in text
    again = parse_config(tomllib.loads(text), "again.toml")
    assert again.params == cfg.params
    a1 = cfg.params.axis(1)
    assert a1.axes.n == 1 and a1.plant.m_s == 0.05
    assert a1.m_m_nom == 0.04 and a1.m_s_nom == 0.035 and a1.friction_comp.F_c == 0.01
    tap = a1.scenario("tap")
    assert tap.x_w is None and tap.seed == 2 and tap.K_h == 250.0
    assert tap.trajectory[1] == (0.14, 0.004) and not tap.per_axis
    assert cfg.params.axis(2).scenario("tap").trajectory[1] == (0.14, None)


def test_identical_axes_give_the_single_axis_metrics_exactly() -> None:
    """N axes with one set of parameters and one trajectory: every axis's metrics and codes
    equal the single-axis run's, bit for bit (the engines batch axes as independent runs)."""
    one, many = _pipe(_doc()), _pipe(_doc(N))
    assert one.design.hash == many.design.hash
    for engine in ("float", "fixed"):
        s1 = simulate(one, "all", engine)
        sn = simulate(many, "all", engine)
        for name in ("tap", "free2"):
            axes = sn.axes[name]
            assert len(axes) == N and [t.run.axis for t in axes] == list(range(N))
            for t in axes:
                assert t.metrics == s1.metrics(name)
                assert np.array_equal(t.code_m, s1.traces[name].code_m)
                assert np.array_equal(t.dac_s, s1.traces[name].dac_s)
            top, m1 = sn.metrics(name), s1.metrics(name)  # the worst of equals; overflows add
            if engine == "fixed":
                assert top.pop("overflow_count") == N * m1.pop("overflow_count")
                assert top.pop("overflow_by_node") == {
                    k: N * v for k, v in m1.pop("overflow_by_node").items()}
            assert top == m1
        if engine == "fixed":
            assert s1.verdict is not None and sn.verdict is not None
            w1, wn = dict(s1.verdict.worst), dict(sn.verdict.worst)
            assert wn.pop("overflow") == N * w1.pop("overflow") > 0
            assert wn == w1


def _axis_doc(doc: dict[str, Any], k: int) -> dict[str, Any]:
    """The single-axis config document of axis ``k`` of an n-axis ``doc``."""
    out = copy.deepcopy(doc)
    out.pop("axes")
    for table in (out.get("plant", {}), *out["scenarios"].values()):
        for key, v in list(table.items()):
            if key == "trajectory":
                table[key] = [[d, t[k] if isinstance(t, list) else t] for d, t in v]
            elif isinstance(v, list):
                if v[k] == "none":
                    del table[key]
                else:
                    table[key] = v[k]
    return out


PER_AXIS = {
    "trajectory": [[0.02, "hold"], [0.14, [0.008, -0.004, 0.011]], [0.08, "hold"],
                   [0.06, [0.0, 0.002, "hold"]]],
    "x_w": [0.005, "none", 0.006], "K_e": [300.0, 300.0, 2000.0], "B_e": [1.0, 0.0, 5.0],
    "seed": [7, 8, 9], "noise_lsb": [0.6, 0.0, 1.2], "K_h": [300.0, 200.0, 350.0]}


def _per_axis_doc() -> dict[str, Any]:
    doc = _doc(N, **PER_AXIS)
    doc["plant"] = {"m_s": [0.035, 0.045, 0.03], "m_m": 0.035, "f_coulomb": [0.0, 0.01, 0.0]}
    doc["controller"] = {"m_s_nom": 0.035}
    return doc


def same_as_singles(many: Pipeline, singles: list[Pipeline], engine: str) -> Any:
    """Axis k of ``many`` has exactly the metrics of ``singles[k]`` on ``engine``, on every
    scenario; the n-axis simulation."""
    sn = simulate(many, "all", engine)
    for k, one in enumerate(singles):
        s1 = simulate(one, "all", engine)
        for name in ("tap", "free2"):
            assert sn.axes[name][k].metrics == s1.metrics(name), (engine, name, k)
    return sn


def test_each_axis_gets_the_metrics_of_its_own_single_axis_run() -> None:
    """Different trajectories, walls, hands, noise seeds and slave masses per axis: axis k
    of the n-axis run has exactly the metrics of the single-axis config made of axis k's
    values (closed loop on both engines, and the exploration's figures)."""
    doc = _per_axis_doc()
    many = _pipe(doc)
    singles = [_pipe(_axis_doc(doc, k)) for k in range(N)]
    for engine in ("float", "fixed"):
        sn = same_as_singles(many, singles, engine)
        for name in ("tap", "free2"):  # the scenario's figures: each its worst axis
            per = [t.metrics for t in sn.axes[name]]
            top = sn.metrics(name)
            assert top["pos_err_rms_um"] == max(m["pos_err_rms_um"] for m in per)
            assert top["peak_fe_N"] == max(m["peak_fe_N"] for m in per)
    # distinct axes really differ (the test above would pass on one run copied N times)
    tap = [t.metrics["pos_err_rms_um"] for t in simulate(many, "tap", "float").axes["tap"]]
    assert len(set(tap)) == N
    figs = evaluate(many, [many.design], _only(many))[0]
    assert [(r.scenario, r.axis) for r in figs.runs] == [
        (s, k) for s in ("tap", "free2") for k in range(N)]
    for k, one in enumerate(singles):
        f1 = evaluate(one, [many.design], _only(one))[0]
        for r1 in f1.runs:
            rn = next(r for r in figs.runs if r.scenario == r1.scenario and r.axis == k)
            assert {**r1.__dict__, "axis": k} == rn.__dict__
    assert figs.pos_diff_max_lsb == max(r.pos_diff_max_lsb for r in figs.runs)
    by = {r.scenario: r for r in figs.by_scenario}
    assert by["tap"].overflow_count == sum(r.overflow_count for r in figs.runs
                                           if r.scenario == "tap")


def test_simulate_json_lists_every_axis_and_one_axis_has_no_axes_key(tmp_path: Path) -> None:
    doc = _per_axis_doc()
    path = tmp_path / "axes.toml"
    path.write_text(config_to_toml(config_from_dict(copy.deepcopy(doc), "axes.toml")))
    r = subprocess.run([exe(), "simulate", "--config", str(path), "--scenario", "tap",
                        "--engine", "fixed", "--json"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 3, r.stderr  # the default design overflows on this fast tap
    out = json.loads(r.stdout)
    assert any(f.startswith("tap axis 2: ") for f in out["verdict"]["failures"])
    tap = out["scenarios"]["tap"]
    assert len(tap["axes"]) == N
    for key in ("pos_err_rms_um", "pos_diff_max_lsb", "peak_fe_N", "fm_diff_max_lsb"):
        assert tap[key] == max(a[key] for a in tap["axes"])
    assert tap["overflow_count"] == sum(a["overflow_count"] for a in tap["axes"])
    one = simulate(_pipe(_doc()), "tap", "fixed").to_json()
    assert "axes" not in one["scenarios"]["tap"]


@pytest.mark.parametrize("change, needle", [
    ({"axes": {"n": 0}}, "[axes].n = 0 is out of range"),
    ({"axes": {"n": 2, "dof": 1}}, "unknown key 'dof' in [axes]"),
    ({"axes": {"n": 2, "plant": "delta"}}, "[axes].plant = 'delta' is not a choice"),
    ({"plant": {"m_s": [0.035, 0.04]}}, "[plant].m_s is a list but [axes] n = 1"),
    ({"axes": {"n": 3}, "plant": {"m_s": [0.035, 0.04]}},
     "[plant].m_s has 2 values but [axes] n = 3"),
    ({"axes": {"n": 2}, "plant": {"m_s": [0.035, "heavy"]}}, "[plant].m_s[1] = 'heavy'"),
    ({"axes": {"n": 2}, "plant": {"m_m": ["x", 0.03]}}, "[plant].m_m[0] = 'x'"),
    ({"axes": {"n": 2}, "scenarios": {"s": {"trajectory": [[0.1, 0.0]], "K_e": 300.0,
                                           "x_w": [0.005, "nope"]}}},
     "x_w[1] = 'nope' is not a number; give a wall position [m] or \"none\""),
    ({"axes": 3}, "[axes] must be a table; give [axes] with n = <axis pairs>"),
    ({"axes": {"n": 2}, "scenarios": {"s": {"trajectory": [[0.1, [0.01]]]}}},
     "trajectory[0] has 1 targets but [axes] n = 2"),
    ({"axes": {"n": 2}, "scenarios": {"s": {"trajectory": [[0.1, 0.0]],
                                           "x_w": [0.005, "none"]}}},
     "has a wall (x_w) on axis 0 but K_e is not > 0"),
    ({"scenarios": {"s": {"trajectory": [[0.1, [0.0, 0.01]]]}}},
     "has a list of targets but [axes] n = 1"),
])
def test_bad_axes_config_is_one_clear_line(change: dict[str, Any], needle: str) -> None:
    doc: dict[str, Any] = {}
    doc.update(change)
    with pytest.raises(UserError) as e:
        config_from_dict(doc, "bad.toml")
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_axes_beyond_the_period_are_refused_in_one_line(tmp_path: Path) -> None:
    """L + (n−1)·II over the control period: every HDL command refuses in one line naming the
    largest n that fits (and, shared, that the parallel datapath would serve them), writing
    nothing."""
    path = tmp_path / "many.toml"
    path.write_text("[axes]\nn = 40\n[hardware]\ndsp = 1\n")
    for argv in (["generate", "verilog", "--out", str(tmp_path / "gen")], ["hw-report"]):
        r = subprocess.run([exe(), *argv, "--config", str(path)], capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 2, r.stderr
        assert ("[axes] n = 40: the 1-unit datapath needs L + (n-1)*II = 28 + 39*26 = 1042 "
                "cycles, more than the 800-cycle control period; at most 30 axes fit, or the "
                "parallel datapath (--dsp 0) serves all of them") in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["many.toml"]


def test_flow_runs_a_device_of_several_axes(tmp_path: Path) -> None:
    """The main job on two axes: every axis in the metrics, the analysis (each axis its own
    plant) and the comparison, the vectors with two lines per period, the code for two axes;
    no hardware report (FXPB_NO_HW: CI time; the n-axis hardware report is checked by the
    hw-report tests below)."""
    doc = _per_axis_doc()
    doc["axes"] = {"n": 2}
    doc["plant"] = {"m_s": [0.035, 0.045], "f_coulomb": [0.0, 0.01]}
    for sc in doc["scenarios"].values():
        for k, v in list(sc.items()):
            if k == "trajectory":
                sc[k] = [[d, t[:2] if isinstance(t, list) else t] for d, t in v]
            elif isinstance(v, list):
                sc[k] = v[:2]
    path = _write(tmp_path, doc)
    out = tmp_path / "out"
    r = subprocess.run([exe(), "flow", "--config", str(path), "--out", str(out)],
                       capture_output=True, text=True, timeout=1200,
                       env={**os.environ, "FXPB_NO_HW": "1"})
    assert r.returncode in (0, 3), r.stdout + r.stderr
    fixed = json.loads((out / "metrics_fixed.json").read_text())
    assert [len(m["axes"]) for m in fixed["scenarios"].values()] == [2, 2, 2, 2, 2]
    an = json.loads((out / "analysis.json").read_text())
    assert len(an["axes"]) == 2 and an["axes"][0]["cases"] != an["axes"][1]["cases"]
    cmp = json.loads((out / "compare.json").read_text())
    assert len(cmp["controllers"]["smc"]["scenarios"]["tap"]["axes"]) == 2
    meta = json.loads((out / "vectors" / "meta.json").read_text())
    assert meta["axes"] == 2
    assert "#define FXPB_N_AXES 2" in (out / "generated" / "c" / "fxpb_controller.h").read_text()
    assert not (out / "hw_report.json").exists()
    assert "hardware report: not made (FXPB_NO_HW is set)" in r.stdout + r.stderr


def _write(tmp_path: Path, doc: dict[str, Any]) -> Path:
    path = tmp_path / "axes.toml"
    path.write_text(config_to_toml(config_from_dict(copy.deepcopy(doc), "axes.toml")))
    return path


def test_c_and_hls_serve_every_axis_per_call_bit_exact(gcc: str, gxx: str, ap_types: Path,
                                                        tmp_path: Path) -> None:
    """The vectors carry every axis (n lines per period, axis 0 first; the stress set of axis
    k from its own seed); the C code's fxpb_step_axes and the HLS top's axis loop compute all
    n per call and their testbenches check every axis's codes and flags in every period, and
    fail on one wrong DAC code of axis 1 or one wrong flag of axis 2."""
    path = _write(tmp_path, _per_axis_doc())
    vec, gen = tmp_path / "vec", tmp_path / "gen"
    for argv in (["vectors", "--out", str(vec), "--scenario", "tap"],
                 ["generate", "c", "--out", str(gen)],
                 ["generate", "hls", "--out", str(gen), "--force"]):
        r = subprocess.run([exe(), *argv, "--config", str(path)], capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    meta = json.loads((vec / "meta.json").read_text())
    assert meta["axes"] == N and meta["sets"]["tap"]["axes"] == N
    lines = (vec / "tap.txt").read_text().splitlines()
    assert len(lines) == N * meta["sets"]["tap"]["steps"]
    many = _pipe(_per_axis_doc())
    runs = [r for r in many.fixed_runs() if r.name == "tap"]
    for k, r in enumerate(runs):  # line k·N + a is axis a's period k, integer by integer
        assert r.codes is not None and r.dac is not None
        got = np.array([[int(x) for x in ln.split()[:4]] for ln in lines[k::N]])
        assert np.array_equal(got[:, :2], r.codes) and np.array_equal(got[:, 2:], r.dac)
    stress = (vec / "stress.txt").read_text().splitlines()
    assert stress[0::N] != stress[1::N]  # each axis its own stress codes
    assert "#define FXPB_N_AXES 3" in (gen / "c" / "fxpb_controller.h").read_text()
    assert "#define FXPB_N_AXES 3" in (gen / "hls" / "fxpb_top.h").read_text()
    for target in ("c", "hls"):
        ok = subprocess.run([exe(), "verify", target, "--config", str(path), "--vectors",
                             str(vec), "--code", str(gen)], capture_output=True, text=True,
                            timeout=900)
        assert ok.returncode == 0, ok.stdout + ok.stderr
        assert "all passed" in ok.stdout
    c_tb, hls_tb = tmp_path / "tb_c", tmp_path / "tb_hls"
    subprocess.run([gcc, "-std=c99", "-O2", "-o", str(c_tb), str(gen / "c" / "fxpb_tb.c"),
                    str(gen / "c" / "fxpb_controller.c")], check=True)
    subprocess.run([gxx, "-std=c++14", "-O1", "-isystem", str(ap_types), "-o", str(hls_tb),
                    str(gen / "hls" / "fxpb_top.cpp"), str(gen / "hls" / "fxpb_tb.cpp")],
                   check=True)
    for tb in (c_tb, hls_tb):
        _corrupted_axes_fail(tb, lines, tmp_path)
    one = tmp_path / "one"  # vectors of one axis against the three-axis config: refused
    subprocess.run([exe(), "vectors", "--out", str(one)], check=True, capture_output=True)
    r = subprocess.run([exe(), "verify", "c", "--config", str(path), "--vectors", str(one)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "vectors are for 1 axis pair(s)" in r.stderr


def _corrupted_axes_fail(exe_tb: Path, lines: list[str], tmp_path: Path) -> None:
    k = 120  # a period in the move, axis 1: its master DAC code off by one
    bad = list(lines)
    f = bad[k * N + 1].split()
    f[2] = str(int(f[2]) + 1)
    bad[k * N + 1] = " ".join(f)
    (tmp_path / "bad1.txt").write_text("\n".join(bad) + "\n")
    r = subprocess.run([str(exe_tb), str(tmp_path / "bad1.txt")], capture_output=True,
                       text=True)
    assert r.returncode == 1 and f"step {k} (line {k * N + 2}): axis 1 dac_m" in r.stdout
    bad = list(lines)
    f = bad[k * N + 2].split()
    f[4] = format(int(f[4], 16) ^ 1, "x")
    bad[k * N + 2] = " ".join(f)
    (tmp_path / "bad2.txt").write_text("\n".join(bad) + "\n")
    r = subprocess.run([str(exe_tb), str(tmp_path / "bad2.txt")], capture_output=True,
                       text=True)
    assert r.returncode == 1 and f"step {k} (line {k * N + 3}): axis 2 overflow flags" in r.stdout
    (tmp_path / "short.txt").write_text("\n".join(lines[:N * 5 + 1]) + "\n")  # a period cut
    r = subprocess.run([str(exe_tb), str(tmp_path / "short.txt")], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "malformed line" in r.stdout


def _axes_set(pipe: Pipeline, steps: int, seed: int = 3) -> Any:
    """A vector set of every axis of ``pipe`` (each axis its own stress codes, open loop)."""
    from fxp_bilateral.engines.sim import open_loop
    from fxp_bilateral.targets.vectors import VectorSet

    from .helpers import stress_codes

    n = pipe.cfg.params.axes.n
    codes = [stress_codes(steps, seed=seed + k) for k in range(n)]
    out, oc, of, _ = open_loop(pipe.design, codes, axes=range(n))
    per = [VectorSet("axes", "stress", codes[k], out[k], of[k], oc[k]) for k in range(n)]
    return dataclasses.replace(per[0], axes=tuple(per[1:]))


PD = str(Path(__file__).resolve().parents[1] / "docs" / "examples" / "pd_controller.py") + \
    ":build"


@pytest.mark.parametrize("controller, dsp, axes, targets", [
    ("smc", 0, 3, ["c", "hls", "verilog", "vhdl"]),
    ("4ch", 1, 2, ["verilog", "vhdl"]),
    # a shared register holding a value only the period end read (now the state memory's):
    # its write must go, or it lands on another axis's live value (a review found it)
    (PD, 1, 2, ["verilog"]),
])
def test_hdl_time_multiplexes_every_axis_bit_exact(controller: str, dsp: int, axes: int,
                                                   targets: list[str], tmp_path: Path) -> None:
    """n axes through one datapath (a new axis every II cycles, per-axis state, outputs and
    flags in memories indexed by axis), parallel and resource-shared: every testbench checks
    every axis's codes and flags, done after exactly L + (n−1)·II enabled cycles, and fails
    on one wrong output code of axis 1 and one wrong flag word of the last axis."""
    from .helpers import check_every_testbench

    for t in targets:
        for tool in {"c": ["gcc"], "hls": ["g++"], "verilog": ["verilator", "iverilog"],
                     "vhdl": ["ghdl"]}[t]:
            need_tool(tool)
    if "hls" in targets:
        need_ap_types()
    pipe = Pipeline(config_from_dict({"axes": {"n": axes}, "hardware": {"dsp": dsp}},
                                     "axes.toml", controller=controller))
    vs = _axes_set(pipe, 700)
    k = 600  # a period late in the set: every axis has state by then
    check_every_testbench(pipe, targets, vs, tmp_path, bad_out=k * axes + 1,
                          bad_flag=k * axes + axes - 1)


def test_the_axis_interval_is_needed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """II is the shortest interval at which no axis overwrites a value another still reads:
    the datapath built with II − 1 fails its own vectors (on the simulator), while II passes
    (test above); and L + (n−1)·II is what the header states."""
    from fxp_bilateral.targets import hdl
    from fxp_bilateral.targets.verify import required_tools, run_set, write_target

    need_tool("iverilog")
    pipe = Pipeline(config_from_dict({"axes": {"n": 3}}, "axes.toml"))
    plan = hdl.HdlPlan(pipe.netlist, pipe.target_options)
    assert 1 < plan.ii < plan.latency
    assert plan.axes_latency == plan.latency + 2 * plan.ii
    text = "".join(render_target_text(pipe))
    assert f"II = {plan.ii}" in text and f"= {plan.axes_latency} (" in text
    vs = _axes_set(pipe, 400)
    good = tmp_path / "good.txt"
    good.write_text(vs.text())
    real = hdl.axis_interval
    monkeypatch.setattr(hdl, "axis_interval", lambda p: real(p) - 1)
    src = tmp_path / "src"
    write_target(pipe, "verilog", src)
    tb = next(t for t in hdl_target("verilog").testbenches() if t.name == "icarus")
    work = tmp_path / "work"
    work.mkdir()
    cmd = tb.build(src, work, required_tools(["verilog"]))
    r = run_set(cmd, tb, "verilog", "axes", good, vs.steps, None)
    assert not r.passed and "FAIL" in r.message, r.message


def render_target_text(pipe: Pipeline) -> list[str]:
    from fxp_bilateral.targets.writer import render_target

    files = render_target(pipe.netlist, pipe.target_options, "verilog")
    return [b.decode() for b in files.values()]


def hdl_target(name: str) -> Any:
    from fxp_bilateral.targets.registry import target

    return target(name)


@pytest.mark.parametrize("controller", ["smc", "4ch", "smc_fc", PD])
def test_every_stage_write_is_in_the_axis_schedule(controller: str) -> None:
    """The datapath as built writes each stage register only in a stage the axis schedule
    counts as that register's (the occupancy II is chosen from): a write the schedule does
    not know of could land on another axis's live value (a review found one on the shared
    datapath), whatever the simulations happen to exercise. Every controller, parallel and
    shared, products by a constant on multipliers and as shift-adds where they save one."""
    from fxp_bilateral.targets import rtl, rtl_build
    from fxp_bilateral.targets.hdl import HdlPlan
    from fxp_bilateral.targets.hdl_axes import occupancy

    for dsp in (0, 1, 2):
        for cm in ("dsp", "auto"):
            pipe = Pipeline(config_from_dict(
                {"axes": {"n": 3}, "hardware": {"dsp": dsp, "const_mult": cm}}, "axes.toml",
                controller=controller))
            plan = HdlPlan(pipe.netlist, pipe.target_options)
            occ = occupancy(plan)
            writes: dict[str, set[int]] = {}
            for x in rtl_build.build(plan).process.run:
                if isinstance(x, rtl.When) and x.strobe is not None:
                    for y in x.body:
                        if isinstance(y, rtl.Load):
                            writes.setdefault(y.dst, set()).add(x.strobe)
            assert writes, "no stage writes found"
            for reg, stages in writes.items():
                if reg.startswith(("n_", "p_", "R", "s_")):
                    spans = occ.get(reg, [])
                    known = {w for w, _ in spans}
                    assert stages <= known, (controller, dsp, cm, reg, stages, known)
                    # a value written is read at least one cycle later (else it holds nothing
                    # and its write is dead: it must not be made)
                    assert all(e > w for w, e in spans), (controller, dsp, cm, reg, spans)


def test_hw_report_of_a_device_gives_ii_latency_and_ram() -> None:
    """Yosys on a two-axis datapath (the small pd example on one unit): the report's n-axis
    keys — II, L + (n−1)·II, the per-axis memories in LUT RAM and no block RAM — in JSON and
    text, and a one-axis report has none of them."""
    from fxp_bilateral.stages.hardware import hw_report
    from fxp_bilateral.targets.hw_report import HwReport, format_trade_off
    from fxp_bilateral.targets.yosys import find_yosys

    need_tool("yosys")
    y = find_yosys("yosys")
    assert y is not None
    doc = {"axes": {"n": 2}, "controller": {"name": PD}, "hardware": {"dsp": 1}}
    rep = hw_report(_pipe(doc), y)
    data = rep.to_json()
    assert data["axes"] == 2 and data["axis_interval"] > 0
    assert data["axes_latency_cycles"] == data["latency_cycles"] + data["axis_interval"]
    assert data["lutram"] > 0 and data["bram"] == 0
    assert f"II = {rep.axis_interval} cycles" in rep.format()
    # was: the rate limit, the axes per period and the trade-off table of one axis
    L, ii, P = data["latency_cycles"], data["axis_interval"], data["period_cycles"]
    assert data["control_rate_hz"] == data["clock_hz"] / data["axes_latency_cycles"]
    most = min(MAX_AXES, (P - L) // ii + 1)  # a config asks for at most MAX_AXES
    assert data["axes_per_datapath"] == most
    assert f"at most {most} through this datapath" in rep.format()
    table = format_trade_off([rep]).splitlines()
    assert table[0].split()[6:8] == ["II", "all"]
    row = table[1].split()
    assert row[-7:-4] == [str(L), str(ii), str(data["axes_latency_cycles"])], row
    one_rep = hw_report(_pipe({"controller": {"name": PD}, "hardware": {"dsp": 1}}), y)
    one = one_rep.to_json()
    assert not set(HwReport.AXES_KEYS) & set(one)
    assert one["control_rate_hz"] == one["clock_hz"] / one["latency_cycles"]
    assert one["axes_per_datapath"] == one["period_cycles"] // one["latency_cycles"]
    assert "II" not in format_trade_off([one_rep]).splitlines()[0].split()


def test_the_summary_and_the_report_name_the_worst_axis() -> None:
    """Was: summary.txt and report.html quoted axis 0's spectral radii (and 'yes') while
    another axis was unstable. Axis 2 of three presses an undamped 1e6 N/m wall (the
    stiffness map's undamped limit is ~3.5e5 N/m), axes 0 and 1 a damped 2e4 N/m one."""
    import types

    from fxp_bilateral.analysis.report import analyze_axes
    from fxp_bilateral.flow import closing_lines
    from fxp_bilateral.report_html import _analysis_section

    hard = {"trajectory": [[0.05, "hold"], [0.3, 0.0092], [0.2, "hold"], [0.2, 0.0]],
            "x_w": 0.005, "K_e": [2e4, 2e4, 1e6], "B_e": [10.0, 10.0, 0.0]}
    pipe = Pipeline(config_from_dict({"axes": {"n": 3}, "scenarios": {"hard": hard}},
                                     "axes.toml"))
    every = analyze_axes(pipe, limit_cycles=False)
    radius = [{c.scenario.name: c.spectrum.radius for c in a.cases} for a in every]
    assert radius[0]["hard"] < 1 < radius[2]["hard"]  # the case itself
    line = closing_lines(every, None)[0]
    assert f"hard {radius[2]['hard']:.6f} (axis 2) UNSTABLE" in line, line
    assert f"{radius[0]['hard']:.6f}" not in line
    res = types.SimpleNamespace(analysis=every[0], analyses=tuple(every), notes=())
    sec = _analysis_section(res, Path("."))  # type: ignore[arg-type]
    assert sec.text[0].startswith("unstable: hard on axis 2"), sec.text
    (_, table), = sec.tables
    assert table.head[0] == "axis" and len(table.rows) == 3 * len(every[0].cases)
    rows = {(r[0], r[1]): r[-1] for r in table.rows}
    assert rows[("2", "hard")] == "NO" and rows[("0", "hard")] == "yes"
    one = types.SimpleNamespace(analysis=every[0], analyses=(every[0],), notes=())
    assert _analysis_section(one, Path(".")).text[0] == "stable on every scenario"  # type: ignore[arg-type]


def test_the_reports_verdict_table_has_a_row_per_axis() -> None:
    """Was: the multi-axis verdict table of report.html gave each scenario's worst axis with
    no axis column; it lists every axis of every scenario, the axis named."""
    import types

    from fxp_bilateral.report_html import _metrics_table

    pipe = _pipe(_per_axis_doc())
    n = pipe.cfg.params.axes.n
    fix, flt = simulate(pipe, "all", "fixed"), simulate(pipe, "all", "float")
    assert fix.verdict is not None
    res = types.SimpleNamespace(fixed_sim=fix, float_sim=flt, verdict=fix.verdict)
    t = _metrics_table(res)  # type: ignore[arg-type]
    assert t.head[:2] == ("scenario", "axis") and len(t.rows) == n * len(fix.traces)
    for row in t.rows:
        m = fix.axes[row[0]][int(row[1])].metrics
        assert row[3] == f"{m['pos_err_rms_um']:.2f}"


def test_the_figure_of_several_axes_is_a_grid_at_most_2400_px_wide(tmp_path: Path) -> None:
    """Was: one row of 3·n panel columns (six axes: 8162 x 616 px). Now a column per
    scenario and a block of rows (position, force, fixed − float) per axis."""
    import struct

    pipe = _pipe(_per_axis_doc())
    n = pipe.cfg.params.axes.n
    fix = simulate(pipe, "all", "fixed")
    png = tmp_path / "f.png"
    fix.plot(png)
    w, h = struct.unpack(">II", png.read_bytes()[16:24])
    assert w <= 2400 and h >= n * 3 * 200, (w, h)  # three panel rows per axis, stacked


def test_the_axes_trade_off_draws_its_figure(tmp_path: Path) -> None:
    """hw-report --axes-trade-off --plot (was refused: --plot drew --trade-off only): the
    figure of every axis's cycles and the cells per n, a refused combination named."""
    import struct

    from click.testing import CliRunner

    from fxp_bilateral.cli.main import cli
    from fxp_bilateral.stages.hardware import AxesTradeOff, hw_report
    from fxp_bilateral.targets.yosys import find_yosys

    need_tool("yosys")
    y = find_yosys("yosys")
    assert y is not None
    rep = hw_report(_pipe({"axes": {"n": 2}, "controller": {"name": PD}}), y)
    L, ii = rep.latency_cycles, rep.axis_interval
    reps = [dataclasses.replace(rep, axes=n, axis_interval=ii if n > 1 else 0,
                                axes_latency_cycles=L + (n - 1) * ii) for n in (1, 2, 3, 6)]
    png = tmp_path / "axes.png"
    AxesTradeOff((*reps, "12 axes, parallel: refused")).plot(png)
    w, h = struct.unpack(">II", png.read_bytes()[16:24])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and w > 800 and h > 300
    r = CliRunner().invoke(cli, ["hw-report", "--plot", str(tmp_path / "x.png")])
    assert r.exit_code == 2 and "--trade-off or --axes-trade-off" in r.output


def test_a_controller_the_config_cannot_run_is_named_in_the_comparison(tmp_path: Path
                                                                        ) -> None:
    """Was: the main job's comparison left a built-in controller out with a progress line
    only; compare.txt, compare.json and the report name it and why."""
    from fxp_bilateral.flow import _compare

    doc = _per_axis_doc()
    doc["smc_fc"] = {"F_c": 2e30}  # only smc_fc reads it: a constant no type can hold
    pipe = _pipe(doc)
    cmp = _compare(pipe, tmp_path, lambda s: None)
    assert [c.name for c in cmp.controllers] == ["smc", "4ch"]
    (name, why), = cmp.left_out
    assert name == "smc_fc" and "constant F_c = 2e+30" in why
    assert f"left out: smc_fc: {why}" in (tmp_path / "compare.txt").read_text()
    assert json.loads((tmp_path / "compare.json").read_text())["left_out"] == {"smc_fc": why}


def test_beyond_three_axes_the_figure_is_one_page_per_three(tmp_path: Path) -> None:
    """Six axes in one PNG were 3036 px tall, the title on the panels: now axes 0-2 go to
    the named file and 3-5 to STEM_axes3-5.png, each page titled with its axes, every run on
    exactly one page; an existing page is not overwritten without --force; the main job's
    page embeds every page."""
    import struct

    from click.testing import CliRunner

    from fxp_bilateral.cli.main import cli
    from fxp_bilateral.plot import fig7_pages
    from fxp_bilateral.report_html import _pages

    six = str(Path(__file__).resolve().parents[1] / "docs" / "examples" / "six_axes.toml")
    png = tmp_path / "f.png"
    r = CliRunner().invoke(cli, ["simulate", "--config", six, "--plot", str(png)])
    assert r.exit_code == 0, r.output
    second = tmp_path / "f_axes3-5.png"
    assert f"wrote {png}" in r.output and f"wrote {second}" in r.output
    for f in (png, second):
        w, h = struct.unpack(">II", f.read_bytes()[16:24])
        assert w <= 2400 and 3 * 2 * 200 <= h <= 1800, (f, w, h)
    pipe = _pipe(_per_axis_doc())
    runs = pipe.float_runs()
    n = pipe.cfg.params.axes.n
    pages = fig7_pages(tmp_path / "g.png", runs)
    assert len(pages) == -(-n // 3)
    assert sorted((r.name, r.axis) for _, rs, _, _ in pages for r in rs) == \
        sorted((r.name, r.axis) for r in runs)
    again = CliRunner().invoke(cli, ["simulate", "--config", six, "--plot", str(png)])
    assert again.exit_code == 2 and "--force" in again.output
    assert [t for _, t, _ in _pages(tmp_path, "f", "x")] == ["x, axes 3-5"]


def test_the_n_axis_integration_note_states_the_sequence_window_rate_and_holding() -> None:
    """INTEGRATION.md for n = 3 was the single-axis text (write, start, "up to 1538 kHz");
    the 3-axis testbench headers said "26 cycles". Now every figure is the plan's: L + (n−1)·II,
    the rate clock/(L + (n−1)·II), no write window (the inputs double-buffered), what holds,
    what is combinational, zeros beyond the last axis."""
    from fxp_bilateral.targets import hdl
    from fxp_bilateral.targets.writer import render_target

    pipe = Pipeline(config_from_dict({"axes": {"n": 3}}, "axes.toml"))
    plan = hdl.HdlPlan(pipe.netlist, pipe.target_options)
    clock = pipe.target_options.clock_hz
    files = render_target(pipe.netlist, pipe.target_options, "vhdl")
    note = files["INTEGRATION.md"].decode()
    assert f"Latency**: {plan.axes_latency} enabled cycles" in note
    assert f"{plan.latency} + 2*{plan.ii}" in note
    assert f"up to {clock / plan.axes_latency / 1e3:.0f} kHz for 3" in note
    assert f"{clock / plan.latency / 1e3:.0f} kHz" not in note  # the single-axis rate
    for words in ("No write window", "double-buffered", "combinational from `out_axis`",
                  "above 2 shows zeros", "as they were at that `done`"):
        assert words in note, words
    tbs = {**files, **render_target(pipe.netlist, pipe.target_options, "verilog")}
    for name in ("fxpb_tb.vhd", "fxpb_tb.v", "fxpb_tb_verilator.cpp"):
        head = tbs[name].decode().split("\n", 20)
        text = "\n".join(head[:20])
        assert f"exactly {plan.axes_latency} enabled" in text, name
        assert f"exactly {plan.latency} enabled" not in text, name


#: (target, its top, testbench, the line, the plant): reading the bank being written, the
#: flags without the held copy (every signal still read: Verilator's lint), the real core
PLANTS = [(t, top, tb, line, plant) for t, top, tbs, plants in (
    ("verilog", "fxpb_top.v", ("icarus", "verilator"), (
        ("wire [2:0] ir_addr = {ib_r, ia_now};", "wire [2:0] ir_addr = {~ib_r, ia_now};"),
        ("y_flags = done_r ? fl_live : fl_held;", "y_flags = fl_live | (fl_held & ~fl_held);"),
        ("wire [2:0] ir_addr = {ib_r, ia_now};", None))),
    ("vhdl", "fxpb_top.vhd", ("ghdl",), (
        ("ir_addr <= ib_r & ia_now;", "ir_addr <= (not ib_r) & ia_now;"),
        ("y_flags <= fl_live when done_r = '1' else fl_held;", "y_flags <= fl_live;"),
        ("ir_addr <= ib_r & ia_now;", None))))
    for tb in tbs for line, plant in plants]


@pytest.mark.parametrize("tgt, top_file, tb_name, line, planted", PLANTS)
def test_a_core_that_lets_the_host_corrupt_it_or_drops_the_held_flags_fails_its_testbench(
        tgt: str, top_file: str, tb_name: str, line: str, planted: str | None,
        tmp_path: Path) -> None:
    """The inputs are double-buffered so that the host cannot corrupt the axes in flight,
    and the flags held from done to done: every HDL testbench writes random codes to random
    axes while they are in flight and checks the last period's codes and flags while the
    next one runs, so a core reading the bank being written, or one showing the live flags
    (planted in the generated HDL), fails it; the real one (None) passes."""
    from fxp_bilateral.targets.verify import required_tools, run_set, write_target

    tb = next(t for t in hdl_target(tgt).testbenches() if t.name == tb_name)
    for tool in tb.tools:
        need_tool(tool)
    pipe = Pipeline(config_from_dict({"axes": {"n": 3}}, "axes.toml"))
    vs = _axes_set(pipe, 600)
    good = tmp_path / "good.txt"
    good.write_text(vs.text())
    src = tmp_path / "src"
    write_target(pipe, tgt, src)
    top = src / top_file
    text = top.read_text()
    assert text.count(line) == 1
    top.write_text(text.replace(line, planted or line))
    work = tmp_path / "work"
    work.mkdir()
    r = run_set(tb.build(src, work, required_tools([tgt])), tb, tgt, "axes", good, vs.steps,
                None)
    assert r.passed == (planted is None), r.message
