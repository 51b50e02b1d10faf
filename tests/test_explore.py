"""Word-length exploration: the batched evaluation against the recorded fixed-point runs, batch
versus one at a time, local processes and a Dask cluster versus one process, early stopping,
and the sweep and optimize commands on a small case."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from fxp_bilateral.api import fixed_report
from fxp_bilateral.cli.main import cli
from fxp_bilateral.errors import UserError
from fxp_bilateral.explore.evaluate import evaluate
from fxp_bilateral.explore.sweep import data_nodes, design_with, parse_wl_range
from fxp_bilateral.fixedpoint.design import Design
from fxp_bilateral.fixedpoint.tables import merge_types
from fxp_bilateral.load import load_config
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.tolerance import Tolerance

from .conftest import IN_CI, need_tool

#: the three experiments, shortened to 0.14-0.17 s (7,000-8,500 steps each)
SMALL = """
[scenarios.free]
trajectory = [[0.02, "hold"], [0.12, 0.008]]
[scenarios.soft]
x_w = 0.005
K_e = 300.0
B_e = 1.0
trajectory = [[0.02, "hold"], [0.15, 0.009]]
[scenarios.hard]
x_w = 0.005
K_e = 20000.0
B_e = 10.0
trajectory = [[0.02, "hold"], [0.15, 0.008]]
"""
TOL = Tolerance(2.0, 8.0, 0)


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("explore") / "small.toml"
    p.write_text(SMALL)
    return p


@pytest.fixture(scope="module")
def pipe(small: Path) -> Pipeline:
    return Pipeline(load_config(small))


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, list(args))
    return r.exit_code, r.stdout, r.stderr


def uniform(pipe: Pipeline, wls: tuple[int, ...]) -> list[Design]:
    names = data_nodes(pipe)
    out = []
    for w in wls:
        d = design_with(pipe, {n: w for n in names}, f"wl{w}")
        assert isinstance(d, Design), d
        out.append(d)
    return out


def figures(pipe: Pipeline, designs: list[Design], **kw: object) -> list:
    return evaluate(pipe, designs, pipe.scenarios, **kw)  # type: ignore[arg-type]


def test_lock_step_kernel_equals_the_recorded_fixed_run(small: Path) -> None:
    """The exploration kernel (nothing recorded, float controller in lock-step) against the
    recorded fixed-point closed loop and the separate float comparison of `simulate`."""
    base = load_config(small)
    names = data_nodes(Pipeline(base))
    for wl, overflows in ((18, True), (24, False)):
        p = Pipeline(dataclasses.replace(base, types=merge_types(
            base.types, {"nodes": {n: {"wl": wl} for n in names}})))
        rep = fixed_report(p).to_json()["scenarios"]
        f = figures(p, [p.design])[0]
        assert (f.overflow_count > 0) == overflows
        for r in f.runs:
            m = rep[r.scenario]
            assert not r.stopped and r.steps == m["steps"]
            assert r.pos_diff_max_lsb == m["pos_diff_max_lsb"]
            assert r.fm_diff_max_lsb == m["fm_diff_max_lsb"]
            assert r.fs_diff_max_lsb == m["fs_diff_max_lsb"]
            assert r.overflow_count == m["overflow_count"]
            assert r.overflow_by_node == m.get("overflow_by_node", {})
            assert r.pos_err_rms_um == pytest.approx(m["pos_err_rms_um"], abs=1e-6)


def test_batch_equals_one_at_a_time_and_split_over_processes(pipe: Pipeline) -> None:
    designs = uniform(pipe, (15, 19, 23, 27))
    batch = figures(pipe, designs, chunk=len(designs))  # one kernel call, 12 runs
    alone = [figures(pipe, [d])[0] for d in designs]
    assert batch == alone  # every integer and float of every run, bit for bit
    assert figures(pipe, designs[::-1], chunk=len(designs)) == batch[::-1]
    assert figures(pipe, designs, jobs=2, chunk=1) == batch
    assert len({f.pos_diff_max_lsb for f in batch}) > 1  # the designs differ


def test_dask_cluster_gives_the_local_results(pipe: Pipeline) -> None:
    try:
        from distributed import LocalCluster
    except ImportError:
        if IN_CI:
            pytest.fail("dask.distributed missing (the test extra installs it)")
        pytest.skip("dask.distributed not installed")
    designs = uniform(pipe, (16, 22, 28))
    local = figures(pipe, designs)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        remote = figures(pipe, designs, scheduler=cluster.scheduler_address, chunk=1)
    assert remote == local


def test_dask_scheduler_that_does_not_answer_is_one_line() -> None:
    code, _, err = run("sweep", "--wl", "20:21", "--scheduler", "tcp://127.0.0.1:9")
    assert code == 2 and err.startswith("error: --scheduler tcp://127.0.0.1:9")
    assert err.count("\n") == 1


def test_early_stop_keeps_every_verdict(pipe: Pipeline) -> None:
    designs = uniform(pipe, (14, 18, 21, 22, 24, 30))
    full = figures(pipe, designs, counted=TOL)  # steps beyond counted at TOL, as fast's
    fast = figures(pipe, designs, stop_beyond=TOL)
    assert [f.meets(TOL) for f in full] == [f.meets(TOL) for f in fast]
    assert any(f.meets(TOL) for f in full) and not all(f.meets(TOL) for f in full)
    for a, b in zip(full, fast, strict=True):
        if a.meets(TOL):
            assert a == b  # a passing run is never cut short
        else:
            assert b.stopped
    assert sum(r.steps_run for f in fast for r in f.runs) < \
        sum(r.steps_run for f in full for r in f.runs)


@pytest.mark.parametrize("spec, needle", [("12", "A:B"), ("a:b", "integers"),
                                          ("20:10", "A <= B"), ("0:8", "1 <= A"),
                                          ("8:65", "<= 64"), ("8:16:0", "STEP")])
def test_wl_range_errors(spec: str, needle: str) -> None:
    with pytest.raises(UserError, match=needle):
        parse_wl_range(spec)


def test_node_selection(pipe: Pipeline) -> None:
    everything = data_nodes(pipe)
    assert data_nodes(pipe, nodes=["v_m", "x_m"]) == ["x_m", "v_m"]  # graph order
    obs = data_nodes(pipe, groups=["observer"])
    assert obs and set(obs) < set(everything)
    assert all(pipe.graph[n].group == "observer" for n in obs)
    with pytest.raises(UserError, match="--group nope"):
        data_nodes(pipe, groups=["nope"])
    with pytest.raises(UserError, match="--node dac_m: not a data node"):
        data_nodes(pipe, nodes=["dac_m"])


def test_sweep_cli_table_csv_json_plot(small: Path, tmp_path: Path) -> None:
    c, png = tmp_path / "s.csv", tmp_path / "s.png"
    code, out, _ = run("sweep", "--config", str(small), "--wl", "14:30:4", "--json",
                       "--csv", str(c), "--plot", str(png))
    assert code == 0
    data = json.loads(out)
    pts = data["points"]
    assert [p["wl"] for p in pts] == [14, 18, 22, 26, 30]
    assert data["scenarios"] == ["free", "soft", "hard"]
    for p in pts:  # the verdict, recomputed from the reported figures
        sc = p["scenarios"].values()
        assert p["pos_diff_max_lsb"] == max(s["pos_diff_max_lsb"] for s in sc)
        assert p["overflow_count"] == sum(s["overflow_count"] for s in sc)
        assert p["meets_tolerance"] == (p["pos_diff_max_lsb"] <= 2 and
                                        p["force_diff_max_lsb"] <= 8 and
                                        p["overflow_count"] == 0)
    ok = [p["meets_tolerance"] for p in pts]
    assert ok[0] is False and ok[-1] is True
    first = max(i for i in range(len(pts)) if not ok[i]) + 1
    assert data["smallest_wl"] == pts[first]["wl"]
    rows = list(csv.DictReader(io.StringIO(c.read_text())))
    assert len(rows) == 15 and rows[0]["wl"] == "14" and rows[0]["scenario"] == "free"
    assert int(rows[-1]["pos_diff_max_lsb"]) == pts[-1]["scenarios"]["hard"]["pos_diff_max_lsb"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the table, and no overwrite without --force
    code, out, _ = run("sweep", "--config", str(small), "--wl", "20:24:2", "--node", "x_m",
                       "--scenario", "hard")
    assert code == 0 and "sweep of 1 nodes over WL 20..24 on hard" in out
    assert "smallest WL meeting it" in out
    lines = out.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("WL"))
    end = lines[head].index("hard") + len("hard")  # a scenario's cells end under its name
    for ln in lines[head + 2: head + 5]:
        pos, force = ln[:end].split()[-1].split("/")
        assert ln[end - 1] != " " and ln[end] == " " and pos.isdigit() and force.isdigit(), ln
    code, _, err = run("sweep", "--config", str(small), "--wl", "20:21", "--csv", str(c))
    assert code == 2 and "--force" in err


def test_optimize_small_case_meets_the_tolerance_and_is_verified(
        small: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "opt.toml"
    args = ["optimize", "--config", str(small), "--group", "position", "--group", "modes",
            "--out", str(out), "--json"]
    code, text, _ = run(*args)
    assert code == 0, text
    data = json.loads(text)
    assert data["optimised"]["cost"] < data["uniform"]["cost"]
    assert data["saved"] == data["uniform"]["cost"] - data["optimised"]["cost"]
    wl = data["word_lengths"]
    # the written config is the design: checked by the recorded fixed-point runs
    p = Pipeline(load_config(out))
    assert {n: p.design.types[n].fx.wl for n in wl} == wl
    assert sum(wl.values()) == data["optimised"]["bits"]
    rep = fixed_report(p).to_json()["scenarios"]
    for m in rep.values():
        assert m["overflow_count"] == 0 and m["pos_diff_max_lsb"] <= 2
        assert max(m["fm_diff_max_lsb"], m["fs_diff_max_lsb"]) <= 8
    # locally optimal: no single node can lose one more bit
    for n, w in wl.items():
        if w == 1:
            continue
        cfg = load_config(out)
        cfg = dataclasses.replace(cfg, types=merge_types(cfg.types, {"nodes": {n: {"wl": w - 1}}}))
        q = Pipeline(cfg)
        r = fixed_report(q).to_json()["scenarios"].values()
        assert not all(m["overflow_count"] == 0 and m["pos_diff_max_lsb"] <= 2 and
                       max(m["fm_diff_max_lsb"], m["fs_diff_max_lsb"]) <= 8 for m in r), n
    # deterministic, and refuses to overwrite
    first = out.read_bytes()
    code, _, err = run(*args)
    assert code == 2 and "--force" in err
    code, _, _ = run(*args, "--force")
    assert code == 0 and out.read_bytes() == first
    # the same bytes on the table interpreter and on the graph kernel (engines/kernel.py)
    for kind in ("table", "graph"):
        monkeypatch.setenv("FXPB_KERNEL", kind)
        code, _, _ = run(*args, "--force")
        assert code == 0 and out.read_bytes() == first, kind
    monkeypatch.delenv("FXPB_KERNEL")
    # generated C of the optimised design, bit-exact on its own vectors
    need_tool("gcc")
    for cmd in (["vectors", "--out", str(tmp_path / "v")],
                ["generate", "c", "--out", str(tmp_path / "g")],
                ["verify", "c", "--vectors", str(tmp_path / "v"), "--code",
                 str(tmp_path / "g")]):
        code, text, err = run(*cmd, "--config", str(out))
        assert code == 0, (cmd, text, err)
    assert "MISMATCH" not in text


def test_the_optimised_config_carries_the_tolerance_it_was_found_against(
        small: Path, tmp_path: Path) -> None:
    """Was: --tolerance adc=…,dac=… went into the written config's header only; its
    [tolerance] kept the input's, so the printed 'flow --config … --verify' judged the design
    by another bound (and failed it)."""
    out = tmp_path / "o.toml"
    code, _, err = run("optimize", "--config", str(small), "--node", "x_m", "--tolerance",
                       "adc=3,dac=40", "--out", str(out))
    assert code == 0, err
    assert "force <= 40 DAC LSB" in out.read_text()
    tol = load_config(out).params.tolerance
    assert (tol.adc, tol.dac, tol.overflow) == (3.0, 40.0, 0)
    assert load_config(small).params.tolerance.dac == 8.0  # not the input's


def test_optimize_refuses_an_impossible_tolerance(small: Path, tmp_path: Path) -> None:
    out = tmp_path / "o.toml"
    code, _, err = run("optimize", "--config", str(small), "--node", "x_m", "--tolerance",
                       "adc=0,dac=0", "--out", str(out))
    assert code == 2 and "no uniform word length" in err and not out.exists()


def test_progress_bar_is_quiet_when_stdout_is_not_a_terminal(small: Path) -> None:
    code, out, err = run("sweep", "--config", str(small), "--wl", "24:25", "--node", "x_m")
    assert code == 0 and "run/s" not in err and "\r" not in err  # CliRunner: no tty
