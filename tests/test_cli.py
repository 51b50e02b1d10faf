"""The command line through click's CliRunner and through the installed console script."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli

SIM_KEYS = {"pos_err_rms_um", "pos_err_max_um", "force_err_rms_mN", "force_err_contact_rms_mN",
            "peak_fh_N", "peak_fe_N", "peak_fm_N", "peak_fs_N", "saturated_steps", "steps",
            "duration_s"}
FIXED_KEYS = {"overflow_count", "pos_diff_max_lsb", "fm_diff_max_lsb", "fs_diff_max_lsb"}


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, list(args))
    return r.exit_code, r.stdout, r.stderr


def test_simulate_json_is_one_object_with_the_documented_keys() -> None:
    code, out, _ = run("simulate", "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data["scenarios"]) == {"free", "soft", "hard"}
    for m in data["scenarios"].values():
        assert SIM_KEYS <= set(m)
        assert m["saturated_steps"] == 0
    assert data["scenarios"]["soft"]["steps"] == 140_000
    assert data["scenarios"]["soft"]["duration_s"] == pytest.approx(2.8)


def test_simulate_fixed_json_adds_the_comparison_keys() -> None:
    code, out, _ = run("simulate", "--engine", "fixed", "--scenario", "hard", "--json")
    assert code == 0
    m = json.loads(out)["scenarios"]["hard"]
    assert (SIM_KEYS | FIXED_KEYS) <= set(m)
    assert m["overflow_count"] == 0 and m["pos_diff_max_lsb"] <= 2


def test_simulate_writes_plot_and_traces_and_refuses_to_overwrite(tmp_path: Path) -> None:
    png, csv, npz = tmp_path / "f.png", tmp_path / "t.csv", tmp_path / "t.npz"
    code, _, _ = run("simulate", "--scenario", "free", "--plot", str(png), "--trace", str(csv))
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = csv.read_text().splitlines()
    assert lines[0] == ("scenario,step,t_s,code_m,code_s,dac_m,dac_s,f_m_N,f_s_N,x_m_m,x_s_m,"
                        "f_h_N,f_e_N,v_m_m_per_s,v_s_m_per_s")  # every physical column: unit
    assert len(lines) == 1 + 125_000
    code, _, _ = run("simulate", "--scenario", "free", "--trace", str(npz))
    assert code == 0
    with np.load(npz) as z:
        assert z["free/codes"].shape == (125_000, 2)
    first = npz.read_bytes()
    code, _, err = run("simulate", "--scenario", "free", "--trace", str(npz))
    assert code == 2 and "--force" in err and npz.read_bytes() == first
    code, _, _ = run("simulate", "--scenario", "free", "--trace", str(npz), "--force")
    assert code == 0 and npz.read_bytes() == first  # deterministic bytes
    with zipfile.ZipFile(npz) as zf:
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--scenario", "nope"], "unknown scenario 'nope'"),
    (["simulate", "--config", "/nonexistent/c.toml"], "config file not found"),
    (["simulate", "--trace", "x.txt"], "use a .csv or .npz"),
    (["simulate", "--plot", "x.jpg"], "PNG"),
    (["simulate", "--bogus"], "No such option"),
    (["quantize", "1.5", "--type", "<±8>"], "cannot parse fixed-point type"),
    (["design", "--config", "/nonexistent.toml"], "not found"),
])
def test_bad_input_is_one_line_exit_2(args: list[str], needle: str) -> None:
    code, out, err = run(*args)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and needle in err
    assert "Traceback" not in err + out


def test_config_init_refuses_to_overwrite(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    assert run("config", "init", str(f))[0] == 0
    text = f.read_text()
    assert "[plant]" in text and "[scenarios.hard]" in text and "[types.nodes]" in text
    f.write_text("mine")
    code, _, err = run("config", "init", str(f))
    assert code == 2 and "--force" in err and f.read_text() == "mine"
    assert run("config", "init", str(f), "--force")[0] == 0 and f.read_text() == text


def test_user_config_changes_a_parameter_and_adds_a_scenario(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text('[controller]\nk_p = 8000.0\n[scenarios.poke]\ntrajectory = [[0.05, 0.002]]\n')
    code, out, _ = run("simulate", "--config", str(f), "--scenario", "poke", "--json")
    assert code == 0
    assert json.loads(out)["scenarios"]["poke"]["steps"] == 2500


def test_quantize_calculator() -> None:
    code, out, _ = run("quantize", "-0.5", "--type", "<±8,2>", "--json")
    assert code == 0
    d = json.loads(out)
    assert (d["raw"], d["hex"], d["value"], d["overflow"]) == (-32, "0xe0", "-0.5", False)
    code, out, _ = run("quantize", "3.99", "--type", "<+-8,2>", "--json")
    d = json.loads(out)
    assert (d["raw"], d["value"], d["overflow"]) == (127, "1.984375", True)


def test_flow_builds_its_folder_and_replaces_it_as_a_whole(tmp_path: Path) -> None:
    out = tmp_path / "build"
    code, _, _ = run("flow", "--out", str(out))
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {"fig7.png", "metrics_float.json", "config.toml"} <= names
    assert {"vectors", "generated", "fig7_fixed.png", "metrics_fixed.json", "design.json",
            "summary.txt"} <= names
    assert {p.name for p in (out / "generated").iterdir()} >= {"c", "hls", "verilog", "vhdl"}
    if shutil.which("yosys") or os.environ.get("CI"):
        assert "hw_report.json" in names  # the main job's hardware report where Yosys is found
    first = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    (out / "stale.txt").write_text("old")
    assert run("flow", "--out", str(out))[0] == 0
    assert not (out / "stale.txt").exists()
    again = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert again == first  # same config, same bytes: no timestamps, no absolute paths
    assert not any(str(tmp_path).encode() in data for data in again.values())
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "keep.txt").write_text("x")
    code, _, err = run("flow", "--out", str(foreign))
    assert code == 2 and "--force" in err and (foreign / "keep.txt").exists()


def test_installed_console_script() -> None:
    exe = shutil.which("fxp-bilateral") or str(Path(sys.executable).parent / "fxp-bilateral")
    if not Path(exe).exists():
        pytest.fail("console script fxp-bilateral is not installed (pip install -e .)")
    r = subprocess.run([exe, "simulate", "--scenario", "nope"], capture_output=True, text=True,
                       env={**os.environ}, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error: unknown scenario")
    r = subprocess.run([exe, "quantize", "0.1", "--type", "fxp-s16/15"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "3277" in r.stdout


def test_top_level_help_lists_every_command_untruncated() -> None:
    code, out, _ = run("--help")
    commands = out[out.index("Commands:"):]
    assert code == 0 and "..." not in commands  # no description cut short
    for name in ("flow", "simulate", "design", "ranges", "quantize", "vectors", "generate",
                 "verify", "hw-report", "regenerate", "config"):
        assert f"  {name} " in out
