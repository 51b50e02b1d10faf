"""Where fixed and float part: the first differing Boolean node and the per-node differences,
checked against the node-by-node reference evaluators (engines/reference.py), and the
internal nodes a trace records."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli
from fxp_bilateral.engines.divergence import divergence
from fxp_bilateral.engines.models import FloatController
from fxp_bilateral.engines.reference import fixed_run, float_run
from fxp_bilateral.engines.sim import diff_nodes, record_nodes
from fxp_bilateral.load import config_from_dict
from fxp_bilateral.model.graph import Graph, Op
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.stages.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
DOF3 = f"{ROOT / 'docs' / 'examples' / 'dof3_switching.py'}:build"


def _switching(wl: int = 16) -> Pipeline:
    """The 3-DoF example's switching controller on one axis at ``wl`` bits: its friction
    table's segment (at step 5684 of hard) and then its dead zone (6004) decide the other way
    in fixed and float."""
    return Pipeline(config_from_dict({"controller": {"name": DOF3},
                                      "types": {"default": {"wl": wl}}}, "sw.toml"))


@pytest.fixture(scope="module")
def sw() -> Pipeline:
    return _switching()


def _reference(pipe: Pipeline, graph: Graph, codes: np.ndarray, names: list[str]
               ) -> tuple[dict[str, list[int]], dict[str, list[float]]]:
    """Every named node at every step on both reference evaluators."""
    pf: dict[str, list[int]] = {n: [] for n in names}
    pl: dict[str, list[float]] = {n: [] for n in names}
    c = [tuple(map(int, r)) for r in codes]
    fixed_run(pipe.design, c, probe=pf)  # type: ignore[arg-type]
    float_run(graph, c, probe=pl)  # type: ignore[arg-type]
    return pf, pl


def _decisions(pipe: Pipeline, pf: dict[str, list[int]], pl: dict[str, list[float]],
               name: str, k: int) -> tuple[object, object]:
    """A decision node's value at step k on both reference evaluators (a Boolean as True or
    False, a segment as its index)."""
    g, d = pipe.graph, pipe.design
    if g.is_boolean(name):
        return bool(pf[name][k]), pl[name][k] != 0.0
    return int(pf[name][k] * d.fx(name).lsb), int(pl[name][k])


@pytest.mark.parametrize("scenario", ["hard", "free"])
def test_the_first_split_is_the_first_decision_the_references_disagree_on(
        sw: Pipeline, scenario: str) -> None:
    """The split's node, step, values and operands are those of the plain node-by-node
    evaluators fed the same ADC codes; every decision (Boolean, table segment) agrees on
    every earlier step. Here the friction table's segment splits first."""
    g = sw.graph
    sim = simulate(sw, scenario, "fixed")
    assert sim.divergence is not None
    s = sim.divergence.first
    assert s is not None and s.node == "fr_m_i" and s.op == "seg"
    run = sim.results[0]
    assert run.codes is not None
    k = s.step
    decisions = [n.name for n in g if g.is_decision(n.name)]
    assert {"dead", "press", "contact", "fr_m_i", "fr_s_i"} <= set(decisions)
    pf, pl = _reference(sw, g, run.codes[: k + 1], decisions + ["vf_m"])
    for b in decisions:
        assert all(_decisions(sw, pf, pl, b, i)[0] == _decisions(sw, pf, pl, b, i)[1]
                   for i in range(k)), b
    assert (s.fixed, s.float) == _decisions(sw, pf, pl, s.node, k) and s.fixed != s.float
    d = sw.design
    assert [o.name for o in s.operands] == ["vf_m"]  # the breakpoints' table left out
    for o in s.operands:
        assert o.fixed == float(pf[o.name][k] * d.fx(o.name).lsb)
        assert o.float == pl[o.name][k]
    assert s.t == k * sw.cfg.params.controller.Ts
    line = sim.table()
    assert f"first part at {s.scenario} step {k} " in line
    assert f"fr_m_i = seg(vf_m) is {s.fixed} in fixed" in line


def test_the_node_differences_equal_the_references_node_by_node(sw: Pipeline) -> None:
    """diff_nodes' largest difference per node in its LSB, and its step, equal the plain
    evaluators' on the first 6,100 steps of hard (the approach, the impact and the split)."""
    g, d = sw.graph, sw.design
    codes = next(r for r in sw.fixed_runs() if r.name == "hard").codes
    assert codes is not None
    codes = codes[:6100]
    nd = diff_nodes(d, sw.float_model, [codes])
    nums = [n.name for n in g if not g.is_decision(n.name) and n.op not in (Op.TABLE, Op.INPUT)]
    decisions = [n.name for n in g if g.is_decision(n.name)]
    pf, pl = _reference(sw, g, codes, nums + decisions)
    idx = {n.name: j for j, n in enumerate(g)}
    for n in decisions:  # the first step and the number of steps the two differ
        differ = [a != b for a, b in (_decisions(sw, pf, pl, n, i) for i in range(len(codes)))]
        j = idx[n]
        assert nd.split_steps[0, j] == sum(differ), n
        assert nd.first_split[0, j] == (differ.index(True) if any(differ) else -1), n
    assert nd.split_steps[0, idx["fr_m_i"]] > 0 and nd.split_steps[0, idx["dead"]] > 0
    compared = 0
    for n in nums:
        q = float(d.fx(n).lsb)
        e = np.abs(np.array([float(v) for v in pf[n]]) * q - np.array(pl[n])) / q
        j = idx[n]
        assert nd.diff_max_lsb[0, j] == (e.max() if e.max() > 0 else 0.0), n
        if e.max() > 0:
            assert nd.diff_at[0, j] == int(np.argmax(e)), n
            compared += 1
    assert compared > 20


def test_a_moved_threshold_moves_the_split_to_it() -> None:
    """Checked on a corrupted float side: the float controller with the dead zone doubled
    parts from the fixed one at node dead at the first step the two dead zones disagree on
    (the plain evaluator's fixed side, numpy's float side), far earlier and more often than
    the true float controller; the reported first split is the earliest decision of all."""
    sw = _switching(24)
    g = sw.graph
    moved = Graph([dataclasses.replace(n, value=2 * n.value) if n.name == "e_dead" else n
                   for n in g], g.outputs, title=g.title, estimates=g.estimates)
    runs = sw.fixed_runs()
    codes = [r.codes for r in runs]
    j = [n.name for n in g].index("dead")
    bad = diff_nodes(sw.design, FloatController(moved), codes)  # type: ignore[arg-type]
    true = diff_nodes(sw.design, sw.float_model, codes)  # type: ignore[arg-type]
    b = int(np.argmax(bad.split_steps[:, j]))
    k = int(bad.first_split[b, j])
    assert k >= 0 and bad.split_steps[b, j] > 10 * max(1, true.split_steps[b, j])
    run = codes[b][: k + 50]
    lsb = sw.cfg.params.LSB_x  # the float side as the graph computes it, in numpy
    dead_float = np.abs(lsb * run[:, 0].astype(float) - lsb * run[:, 1]) < 4e-5
    pf: dict[str, list[int]] = {"dead": []}
    fixed_run(sw.design, [tuple(map(int, c)) for c in run], probe=pf)  # type: ignore[misc]
    differ = np.array(pf["dead"], dtype=bool) != dead_float
    assert k == int(np.argmax(differ)) and differ.any()
    div = divergence(sw.design, FloatController(moved), runs)
    firsts = bad.first_split[b][bad.first_split[b] >= 0]
    split = next(s for s in div.splits if s.scenario == runs[b].name)
    assert split.step == int(firsts.min())


def test_the_trace_records_internal_nodes_fixed_and_float(sw: Pipeline, tmp_path: Path
                                                          ) -> None:
    """simulate --trace --node: the fixed node's real value and the float controller's on
    the same codes, per step, equal the reference evaluators'; bad names are one line."""
    cfg = tmp_path / "sw.toml"
    cfg.write_text(f'[controller]\nname = "{DOF3}"\n[types.default]\nwl = 16\n')
    out = tmp_path / "t.csv"
    r = CliRunner().invoke(cli, ["simulate", "--config", str(cfg), "--engine", "fixed",
                                  "--scenario", "free", "--trace", str(out), "--node", "vf_m",
                                  "--node", "contact"])
    assert r.exit_code in (0, 3), r.output
    rows = list(csv.DictReader(out.open()))
    codes = np.array([[int(x["code_m"]), int(x["code_s"])] for x in rows[:2000]])
    pf, pl = _reference(sw, sw.graph, codes, ["vf_m", "contact"])
    lsb = float(sw.design.fx("vf_m").lsb)
    assert [float(x["node_vf_m"]) for x in rows[:2000]] == [v * lsb for v in pf["vf_m"]]
    assert [float(x["node_vf_m_float"]) for x in rows[:2000]] == pl["vf_m"]
    assert [float(x["node_contact"]) for x in rows[:2000]] == [float(v) for v in pf["contact"]]
    for args, msg in (
            (["--node", "vf_x", "--trace", str(tmp_path / "u.csv")],
             "--node vf_x: the controller has no node 'vf_x'; did you mean"),
            (["--node", "vf_m"], "--node records into the trace file: give --trace"),
            (["--node", "fr_m_tab", "--trace", str(tmp_path / "u.csv")], "is a table")):
        bad = CliRunner().invoke(cli, ["simulate", "--config", str(cfg), *args])
        assert bad.exit_code == 2 and msg in bad.output, bad.output
        assert "Traceback" not in bad.output and not (tmp_path / "u.csv").exists()


def test_the_float_engine_records_nodes_and_the_api_gives_them(sw: Pipeline) -> None:
    sim = simulate(sw, "free", "float")
    cols = sim.node_values(["dpos"])[("free", 0)]
    assert list(cols) == ["dpos"]
    r = sim.results[0]
    assert r.codes is not None
    flt = record_nodes(sw.float_model, [r.codes], ["dpos"])[0][:, 0]
    assert np.array_equal(cols["dpos"], flt)
    lsb = sw.cfg.params.LSB_x  # x_m − x_s as the graph computes it
    assert np.array_equal(cols["dpos"], lsb * r.codes[:, 0].astype(float) - lsb * r.codes[:, 1])


def test_both_motors_read_one_friction_table() -> None:
    """lut(…, table=) reads an earlier table: one TABLE node per table, two readers."""
    g = _switching().graph
    tables = [n.name for n in g if n.op is Op.TABLE]
    assert tables == ["fr_m_xs", "fr_m_tab", "fr_m_sl"]
    readers = {n.name for n in g if n.op in (Op.TVAL, Op.SEG) and "fr_m_tab" in n.args
               or n.op is Op.SEG}
    assert {"fr_m_v", "fr_s_v", "fr_m_i", "fr_s_i"} <= readers


def test_the_users_3dof_switching_controller_meets_a_switching_tolerance() -> None:
    """docs/examples/dof3.toml (three axes, 0.08–0.12 N of friction, the switching PD with a
    shared friction table): the largest-difference tolerance fails it at every word length
    (its friction makes the closed loops drift apart), figures + beyond (≤ 1 % of steps
    beyond 20 ADC / 8 DAC LSB) meets it at 24 bits, and 16 and 12 bits fail it."""
    from fxp_bilateral.explore.evaluate import evaluate
    from fxp_bilateral.explore.sweep import design_with
    from fxp_bilateral.load import load_config
    from fxp_bilateral.tolerance import parse_tolerance

    pipe = Pipeline(load_config(ROOT / "docs" / "examples" / "dof3.toml"))
    assert pipe.cfg.params.axes.n == 3
    names = [n.name for n in pipe.graph.quantized if n.io is None]
    designs = [design_with(pipe, {n: w for n in names}, f"wl{w}") for w in (24, 16, 12)]
    strict = pipe.cfg.params.tolerance
    switching = parse_tolerance("figures=0.1,beyond=0.01,adc=20,dac=8", strict)
    figs = evaluate(pipe, designs, pipe.scenarios, counted=switching)  # type: ignore[arg-type]
    assert [f.meets(switching) for f in figs] == [True, False, False]
    assert not any(f.meets(strict) for f in figs)
    uncounted = evaluate(pipe, designs[:1], pipe.scenarios)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="counted at"):  # not silently "no step beyond"
        uncounted[0].meets(switching)
