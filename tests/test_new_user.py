"""A new user's second hour (issue 20): every defect found trying every command, each with the
regression test that failed on the code it was found on."""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral import fileio
from fxp_bilateral.cli.main import cli
from fxp_bilateral.load import load_config
from fxp_bilateral.pipeline import Pipeline

from .conftest import need_ap_types, need_tool

ROOT = Path(__file__).resolve().parents[1]
VECTORS = ROOT / "vectors"
PD = ROOT / "docs" / "examples" / "pd_controller.py"


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, list(args))
    return r.exit_code, r.stdout, r.stderr


def one_error_line(err: str) -> str:
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err


@pytest.fixture
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A fresh working folder outside the repository."""
    monkeypatch.chdir(tmp_path)
    yield tmp_path


# --- 1. the default folders of vectors, generate and verify work together ----------------------

def test_vectors_and_verify_defaults_meet_outside_the_repository(in_tmp: Path) -> None:
    need_tool("gcc")
    code, out, err = run("vectors", "--scenario", "free")
    assert code == 0, err
    assert (in_tmp / "build" / "vectors" / "meta.json").is_file()
    code, out, err = run("verify", "c")  # reads build/vectors, where vectors wrote them
    assert code == 0, err
    assert "all passed" in out
    code, out, err = run("generate", "c")
    assert code == 0, err
    code, out, err = run("generate", "c")  # its own folder: replaced
    assert code == 0, err


# --- 2. an explicit ap_types folder is used or refused; verify names the headers ---------------

def test_an_ap_types_folder_without_ap_fixed_h_is_refused(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    code, out, err = run("verify", "hls", "--vectors", str(VECTORS), "--ap-types",
                         str(tmp_path / "empty"))
    assert code == 2, (out, err)
    assert str(tmp_path / "empty") in one_error_line(err) and "ap_fixed.h" in err


def test_fxp_ap_types_without_ap_fixed_h_is_refused(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FXP_AP_TYPES", str(tmp_path))
    code, out, err = run("verify", "hls", "--vectors", str(VECTORS))
    assert code == 2, (out, err)
    assert "FXP_AP_TYPES" in one_error_line(err) and str(tmp_path) in err


def test_verify_names_the_headers_it_compiled_against(tmp_path: Path) -> None:
    need_tool("g++")
    ap = need_ap_types()
    vec = tmp_path / "v"
    assert run("vectors", "--controller", str(PD), "--scenario", "free", "--out", str(vec))[0] == 0
    code, out, err = run("verify", "hls", "--controller", str(PD), "--vectors", str(vec))
    assert code == 0, err
    assert f"ap_types headers: {ap}" in out and "hls4ml 1.3.0" in out
    from fxp_bilateral.api import Verification
    from fxp_bilateral.toolchain import require_ap_types

    copy = tmp_path / "mine"
    shutil.copytree(ap, copy)
    found = require_ap_types(copy)  # what verify --ap-types compiles against
    assert (found.path, found.source) == (copy, "--ap-types")
    assert found.version.startswith("ap_fixed.h sha256 ") and found.line() in \
        Verification((), found).table()


# --- 3. simulate --engine fixed judges its figures -----------------------------------------------

def test_simulate_fixed_judges_the_figures_against_the_tolerance(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[types.default]\nwl = 18\n")  # 15 DAC LSB off the float on the hard wall
    code, out, err = run("simulate", "--engine", "fixed", "--config", str(cfg), "--scenario",
                         "hard")
    assert code == 3, (out, err)
    verdict = [ln for ln in out.splitlines() if "tolerance" in ln]
    assert verdict == ["design FAILS the tolerance (adc=2, dac=8, overflow=0): hard: force 15 "
                       "DAC LSB > 8"], out
    hard = next(ln for ln in out.splitlines() if ln.startswith("hard: overflows"))
    assert "max 1 ADC LSB" in hard and "15 (> 8)/15 (> 8) DAC LSB" in hard  # marked
    code, out, err = run("simulate", "--engine", "fixed", "--config", str(cfg), "--scenario",
                         "hard", "--json")
    assert code == 3 and json.loads(out)["verdict"]["ok"] is False
    code, out, _ = run("simulate", "--engine", "fixed", "--scenario", "hard")
    assert code == 0 and "design meets the tolerance" in out and "(>" not in out


# --- 4. ADC saturation is counted, warned about and judged --------------------------------------

FAR = '[scenarios.far]\ntrajectory = [[0.2, 0.04], [0.05, "hold"]]\n'


def test_adc_saturation_is_counted_warned_about_and_judged(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text(FAR)
    code, out, err = run("simulate", "--config", str(cfg), "--scenario", "far", "--json")
    assert code == 0, err
    got = json.loads(out)["scenarios"]["far"]["adc_saturated_steps"]
    # independently: the steps whose true position code lies outside the 16-bit range
    pipe = Pipeline(load_config(cfg))
    r = pipe.float_runs(pipe.select("far"))[0]
    assert r.phys is not None
    raw = np.floor(r.phys[:, :2] / pipe.cfg.params.LSB_x + 0.5)
    expected = int(np.count_nonzero(((raw > 32767) | (raw < -32768)).any(axis=1)))
    assert got == expected > 1000
    assert "warning: scenario far: ADC saturated" in err
    code, out, err = run("simulate", "--engine", "fixed", "--config", str(cfg), "--scenario",
                         "far")
    assert code == 3 and "far: ADC saturated" in out
    code, out, _ = run("simulate", "--scenario", "free", "--json")
    assert json.loads(out)["scenarios"]["free"]["adc_saturated_steps"] == 0


# --- 5. single-file outputs honour the umask ----------------------------------------------------

@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_file_outputs_honour_the_umask(tmp_path: Path, umask: int, mode: int) -> None:
    old = os.umask(umask)
    try:
        assert run("config", "init", str(tmp_path / "c.toml"))[0] == 0
        fileio.write_atomic(tmp_path / "x.json", "{}\n")
        fileio.write_with(tmp_path / "p.png", lambda p: p.write_bytes(b"png"))
        fileio.write_folder(tmp_path / "d", {"a.txt": b"a"})
    finally:
        os.umask(old)
    for f in ("c.toml", "x.json", "p.png", "d/a.txt"):
        assert stat.S_IMODE((tmp_path / f).stat().st_mode) == mode, f


# --- 6. one writer per output folder; stale temporary folders are removed -----------------------

def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path: Path) -> None:
    out = tmp_path / "v"
    with fileio.folder_lock(out):
        code, _, err = run("vectors", "--scenario", "free", "--out", str(out))
        assert code == 2
        assert "another fxp-bilateral run" in one_error_line(err) and str(out) in err
        with pytest.raises(fileio.UserError, match="another fxp-bilateral run"):
            fileio.write_folder(out, {"a": b"1"})
    assert not out.exists()
    fileio.write_folder(out, {"a": b"1"})  # released: the next writer goes ahead
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]  # no lock file left behind


def test_stale_temporary_folders_of_dead_runs_are_removed(tmp_path: Path) -> None:
    out = tmp_path / "b"
    dead = tmp_path / ".b.k2j_4h5g"  # a killed run's folder, half written
    dead.mkdir()
    (dead / fileio.MARKER).write_text("made by fxp-bilateral\n")
    (dead / "metrics_float.json").write_text("{")
    old = tmp_path / ".b.old.a1b2c3d4"  # a killed swap's previous folder
    (old / "b").mkdir(parents=True)
    (old / fileio.MARKER).write_text("made by fxp-bilateral\n")
    mine = tmp_path / ".b.notmine"  # not made by this tool: kept
    mine.mkdir()
    fileio.write_folder(out, {"a.txt": b"a"})
    assert sorted(p.name for p in tmp_path.iterdir()) == [".b.notmine", "b"]


def test_the_exit_status_table_lists_every_status() -> None:
    doc = (ROOT / "docs" / "reference.md").read_text()
    table = doc[doc.index("## Exit statuses"):]
    table = table[:table.index("\n## ")]
    assert {int(m) for m in re.findall(r"^\| (\d+) \|", table, re.M)} == {0, 1, 2, 3, 130}


# --- 7. writing a controller --------------------------------------------------------------------

def controller(tmp_path: Path, body: str, name: str = "mine.py") -> str:
    f = tmp_path / name
    f.write_text("from fxp_bilateral.controllers import GraphBuilder, Op\n" + body)
    return str(f)


WRONG_FIELD = """def build(p):
    b = GraphBuilder()
    b.const("lim", p.plant.fmax)
    return b.build([])
"""
RAISES = """def helper(p):
    return 1.0 / (p.plant.m_m - p.plant.m_m)
def build(p):
    b = GraphBuilder()
    b.const("k", helper(p))
    return b.build([])
"""
NAMED = """def build(p):
    b = GraphBuilder()
    b.input("{a}", 16)
    b.input("pos_s", 16)
    b.const("k", 0.5)
    b.output("y", Op.MUL, "k", "{a}", bits=16)
    b.output("z", Op.MUL, "k", "pos_s", bits=16)
    return b.build(["y", "z"])
"""


def test_a_wrong_params_field_lists_the_fields(tmp_path: Path) -> None:
    code, _, err = run("design", "--controller", controller(tmp_path, WRONG_FIELD))
    assert code == 2
    one_error_line(err)
    assert "'Plant' object has no attribute 'fmax'" in err
    assert "p.plant fields: m_m, m_s, f_max" in err and "docs/reference.md" in err


def test_an_exception_in_build_keeps_its_type_and_the_users_frame(tmp_path: Path) -> None:
    code, _, err = run("design", "--controller", controller(tmp_path, RAISES))
    assert code == 2
    one_error_line(err)
    assert "ZeroDivisionError" in err
    assert "mine.py:3 in helper: return 1.0 / (p.plant.m_m - p.plant.m_m)" in err


@pytest.mark.parametrize("name, needle", [("int", "C target: node 'int'"),
                                          ("signal", "reserved word"),
                                          ("fxpb_x", "C target: node 'fxpb_x'")])
def test_reserved_names_are_refused_when_the_graph_loads(tmp_path: Path, name: str,
                                                         needle: str) -> None:
    ref = controller(tmp_path, NAMED.format(a=name))
    for args in (["design"], ["generate", "vhdl", "--out", str(tmp_path / "g")],
                 ["simulate", "--scenario", "free"]):
        code, _, err = run(*args, "--controller", ref)
        assert code == 2, (args, err)
        assert needle in one_error_line(err)
    assert not (tmp_path / "g").exists()


def test_a_relative_controller_name_is_taken_from_the_config_folder(in_tmp: Path) -> None:
    (in_tmp / "sub").mkdir()
    shutil.copy(PD, in_tmp / "sub" / "pd.py")
    (in_tmp / "sub" / "c.toml").write_text('[controller]\nname = "pd.py:build"\n')
    code, out, err = run("design", "--config", "sub/c.toml")
    assert code == 0, err
    assert "pos_m" in out
    code, out, err = run("config", "show", "--config", "sub/c.toml")
    assert 'name = "sub/pd.py:build"' in out  # relative to where the command runs


# --- 8. figures ----------------------------------------------------------------------------------

def legend_texts(fig: object) -> list[str]:
    out = []
    for ax in fig.axes:  # type: ignore[attr-defined]
        leg = ax.get_legend()
        if leg is not None:
            out += [t.get_text() for t in leg.get_texts()]
    return out


@pytest.fixture(scope="module")
def pd_analysis() -> object:
    from fxp_bilateral.analysis.report import analyze

    return analyze(Pipeline(load_config(None, controller=str(PD))), limit_cycles=False)


def test_figures_of_a_controller_without_observers_do_not_name_them(pd_analysis: object
                                                                     ) -> None:
    import matplotlib.pyplot as plt

    a = pd_analysis
    fig = a.stiffness_figure()  # type: ignore[attr-defined]
    texts = legend_texts(fig)
    assert texts and not any("observer" in t or "eq. 54" in t for t in texts), texts
    plt.close(fig)
    fig = a.transparency_figure()  # type: ignore[attr-defined]
    texts = legend_texts(fig)
    assert not any("observer" in t for t in texts), texts
    eta = next(ln for ln in fig.axes[1].get_lines() if ln.get_label().startswith("η − 1"))
    tp = a.twoports["observer"]  # type: ignore[attr-defined]
    assert np.abs(tp.eta - 1).max() < 1e-9  # the PD's η is 1 up to round-off ...
    assert not np.any(eta.get_ydata())  # ... drawn as exactly 0
    assert "round-off" in eta.get_label()
    plt.close(fig)


def test_the_stiffness_map_does_not_draw_the_search_ceiling_as_a_limit() -> None:
    import matplotlib.pyplot as plt

    from fxp_bilateral.analysis.report import analyze

    a = analyze(Pipeline(), limit_cycles=False)
    fig = a.stiffness_figure()
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines() if not ln.get_label().startswith("_")}
    obs0 = next(v for k, v in lines.items() if "observer" in k and "delay 0" in k)
    obs1 = next(v for k, v in lines.items() if "observer" in k and "delay 1" in k)
    y = np.asarray(obs0.get_ydata(), dtype=float)
    assert np.isnan(y).sum() >= 7 and np.nanmax(y) < 1e9  # "stable to 1e9" is no point of it
    assert obs0.get_marker() != obs1.get_marker()  # the two delays look different
    assert any("search" in k and "1e9" in k for k in lines), list(lines)
    plt.close(fig)


def test_compare_figure_uses_titles_line_styles_and_micrometres() -> None:
    import matplotlib.pyplot as plt

    from fxp_bilateral.compare import compare_controllers
    from fxp_bilateral.pipeline import Pipeline

    cmp = compare_controllers(Pipeline(load_config(None)), ["smc", str(PD)], "free")
    fig = cmp.figure()
    texts = legend_texts(fig)
    assert not any(str(PD) in t or "pd_controller.py" in t for t in texts), texts
    assert any("bilateral PD position controller" in t for t in texts), texts
    ax = fig.axes[0]
    styles = {ln.get_label(): ln.get_linestyle() for ln in ax.get_lines()}
    assert len({styles[k] for k in styles if k.startswith("x_m ")}) == 2, styles
    labels = [a.get_ylabel() for a in fig.axes]
    assert any("µm" in s for s in labels) and not any("um]" in s for s in labels), labels
    plt.close(fig)


# --- 9. small ----------------------------------------------------------------------------------

def test_the_readme_sweep_output_is_what_sweep_prints() -> None:
    readme = (ROOT / "README.md").read_text()
    block = readme[readme.index("$ fxp-bilateral sweep --plot docs/sweep.png\n"):]
    block = block[block.index("\n") + 1:block.index("```")]
    code, out, err = run("sweep")
    assert code == 0, err
    shown, printed = block.splitlines(), out.splitlines()
    starts = [i for i, ln in enumerate(printed) if ln == shown[0]]
    assert any(printed[i:i + len(shown)] == shown for i in starts), out
    assert shown[-1] != shown[-2]


def test_hw_report_text_names_the_lut_cells() -> None:
    from fxp_bilateral.targets.hw_report import HwReport

    rep = HwReport("yosys", "0" * 16, 25, 2633, 2121, 801, 0, 0, 7, 23, 0, 9.0, 26, 25, 6,
                   40_000_000, 40e6 / 26, 800, 25, 944)
    text = rep.format()
    assert "LUT6 (incl. INV)" not in text and "LUT (LUT1-6, incl. INV)" in text


LONG = """def build(p):
    b = GraphBuilder()
    b.input("position_code_master", 16)
    b.input("position_code_slave", 16)
    b.const("newton_per_code_k", 0.5)
    b.op("difference_of_codes", Op.SUB, "position_code_master", "position_code_slave")
    b.output("force_m", Op.MUL, "newton_per_code_k", "difference_of_codes", bits=16)
    b.output("force_s", Op.NEG, "difference_of_codes", bits=16)
    return b.build(["force_m", "force_s"])
"""


def table_block(text: str, head: str) -> list[str]:
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith(head))
    j = next((k for k in range(i + 1, len(lines)) if not lines[k].strip()), len(lines))
    return lines[i:j]


def test_design_and_analyze_tables_are_aligned(tmp_path: Path) -> None:
    code, out, err = run("design", "--controller", controller(tmp_path, LONG))
    assert code == 0, err
    rows = table_block(out, "node ")
    head = rows[0]
    assert len(rows) == 6
    for r in rows[1:]:
        t = re.search(r"<[^>]+>", r)
        assert t is not None and t.start() == head.index("type"), (r, head)
        assert len(r) == len(head), (r, head)  # the last column (ovf) right-aligned
    consts = table_block(out, "constant ")
    assert {len(r) for r in consts} == {len(consts[0])}
    from fxp_bilateral.analysis.report import analyze

    text = analyze(Pipeline(), narrow_wl=None).format()
    for head in ("case ", "design "):
        rows = table_block(text, head)
        assert len(rows) >= 4 and {len(r) for r in rows} == {len(rows[0])}, rows


def test_quantize_spells_hex_alike_in_text_and_json() -> None:
    code, out, _ = run("quantize", "0.1", "--type", "<±16,4>")
    assert code == 0
    text_hex = next(ln.split()[1] for ln in out.splitlines() if ln.startswith("hex"))
    code, out, _ = run("quantize", "0.1", "--type", "<±16,4>", "--json")
    assert json.loads(out)["hex"] == text_hex == "0x019a"


@pytest.mark.parametrize("args", [["--", "0.0078", "--type", "<±8,0>"],
                                  ["--", "-0.0078", "--type", "<±8,0>"],
                                  ["--type", "<±8,0>", "--", "-0.0078"],
                                  ["-0.0078", "--type", "<±8,0>"]])
def test_quantize_takes_options_after_a_double_dash(args: list[str]) -> None:
    code, out, err = run("quantize", *args)
    assert code == 0, err
    assert "0.0078" in out


def test_more_multiplier_units_than_the_schedule_uses_are_named(tmp_path: Path) -> None:
    code, out, err = run("generate", "verilog", "--dsp", "8", "--out", str(tmp_path / "g"))
    assert code == 0, err
    assert "--dsp 8: the schedule uses 3 multiplier units" in err  # as hw-report says it
    code, out, err = run("generate", "verilog", "--dsp", "3", "--out", str(tmp_path / "h"))
    assert code == 0 and "note:" not in err


def test_every_environment_variable_read_is_documented() -> None:
    doc = (ROOT / "docs" / "reference.md").read_text()
    names = set()
    for f in (ROOT / "fxp_bilateral").rglob("*.py"):
        names |= set(re.findall(r"environ(?:\.get)?[\[(]\"([A-Z][A-Z0-9_]+)\"", f.read_text()))
    assert {"FXPB_NO_CACHE", "XDG_CACHE_HOME", "FXP_AP_TYPES"} <= names
    assert not [n for n in sorted(names) if f"`{n}`" not in doc]


# --- CLI registration ------------------------------------------------------------------------

def test_a_missing_command_module_is_an_import_error() -> None:
    code = ("import sys; sys.modules['fxp_bilateral.cli.sweep_cmd'] = None\n"
            "import fxp_bilateral.cli.main\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and "ModuleNotFoundError: import of fxp_bilateral.cli.sweep_cmd" \
        in r.stderr, r.stderr  # (on the code it was found on: exit 0, no sweep command)


def test_every_command_is_registered() -> None:
    assert set(cli.commands) == {
        "flow", "simulate", "design", "ranges", "quantize", "vectors", "generate", "verify",
        "hw-report", "sweep", "optimize", "analyze", "compare", "config", "regenerate"}
