"""Bad input, everywhere: the installed console script on every kind of bad input.

Each case: a non-zero exit, one line ``error: …`` naming the key, file or tool, no traceback,
nothing partial written and nothing existing overwritten. Then interrupted runs (SIGINT,
SIGTERM, SIGKILL while the main job writes) leave the previous outputs intact.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VECTORS = ROOT / "vectors"


def exe() -> str:
    found = shutil.which("fxp-bilateral") or str(Path(sys.executable).parent / "fxp-bilateral")
    if not Path(found).exists():
        pytest.fail("console script fxp-bilateral is not installed (pip install -e .)")
    return found


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


TRAJ = 'trajectory = [[0.01, "hold"]]'
#: a user controller whose two inputs are named {a} and {b}
NAMED = """from fxp_bilateral.controllers import GraphBuilder, Op
def build(p):
    b = GraphBuilder()
    b.input("{a}", 16)
    b.input("{b}", 16)
    b.const("k", 0.5)
    b.output("y", Op.MUL, "k", "{a}", bits=16)
    b.output("z", Op.MUL, "k", "{b}", bits=16)
    return b.build(["y", "z"])
"""
#: a user controller whose graph loops without a register
CYCLE = """from fxp_bilateral.controllers import GraphBuilder, Op
def build(p):
    b = GraphBuilder()
    b.input("a", 16)
    b.input("c", 16)
    b.op("p", Op.ADD, "a", "q")
    b.op("q", Op.ADD, "c", "p")
    b.output("y", Op.NEG, "p", bits=16)
    b.output("z", Op.NEG, "q", bits=16)
    return b.build(["y", "z"])
"""
#: a user controller whose build function evaluates {expr} (line 3)
RAISES = """from fxp_bilateral.controllers import GraphBuilder
def build(p):
    k = {expr}
    return GraphBuilder().build([])
"""
#: (id, files to create, arguments, text the error line must contain); {d} is the folder
#: a controller whose friction table follows each axis's f_coulomb: refused (one datapath)
AXIS_TABLE = """from fxp_bilateral.controllers import GraphBuilder, Op
def build(p):
    b = GraphBuilder()
    b.input("pos_m", p.sensors.adc_bits, "in")
    b.input("pos_s", p.sensors.adc_bits, "in")
    b.op("e", Op.SUB, "pos_m", "pos_s")
    b.lut("fr", "e", [0.0, p.plant.f_coulomb, 1.0], x_min=0.0, x_max=2.0)
    b.output("dac_m", Op.NEG, "fr", bits=p.sensors.dac_bits)
    b.output("dac_s", Op.NEG, "e", bits=p.sensors.dac_bits)
    return b.build(["dac_m", "dac_s"])
"""

CASES: list[tuple[str, dict[str, str], list[str], str]] = [
    ("toml-syntax", {"c.toml": "[plant\nm_m = 1"}, ["simulate", "--config", "{d}/c.toml"],
     "invalid TOML"),
    ("unknown-table", {"c.toml": "[planet]\nm_m = 1\n"}, ["design", "--config", "{d}/c.toml"],
     "unknown table [planet]"),
    ("unknown-key", {"c.toml": "[plant]\nmass = 1\n"}, ["simulate", "--config", "{d}/c.toml"],
     "unknown key 'mass'"),
    ("wl-0", {"c.toml": "[types.default]\nwl = 0\n"}, ["design", "--config", "{d}/c.toml"],
     "[types.default].wl = 0"),
    ("wl-65", {"c.toml": "[types.default]\nwl = 65\n"}, ["design", "--config", "{d}/c.toml"],
     "[types.default].wl = 65"),
    ("type-wl-0", {"c.toml": '[types.nodes]\nu_c = "<±0,3>"\n'},
     ["design", "--config", "{d}/c.toml"], "u_c"),
    ("absurd-iwl", {"c.toml": '[types.nodes]\nx_m = "<±25,500>"\n'},
     ["design", "--config", "{d}/c.toml"], "IWL"),
    ("unknown-round", {"c.toml": '[types.default]\nround = "nearest"\n'},
     ["design", "--config", "{d}/c.toml"], "unknown rounding mode 'nearest'"),
    ("unknown-overflow", {"c.toml": '[types.nodes]\nu_c = { overflow = "clip" }\n'},
     ["design", "--config", "{d}/c.toml"], "unknown overflow mode 'clip'"),
    ("unrepresentable-const", {"c.toml": '[types.nodes]\nk_p = "<±8,2>"\n'},
     ["generate", "c", "--config", "{d}/c.toml", "--out", "{d}/g"], "constant k_p"),
    ("over-128-bits", {"c.toml": '[types.nodes]\nu_c = "<±64,-64>"\nu_d = "<±64,64>"\n'},
     ["generate", "c", "--config", "{d}/c.toml", "--out", "{d}/g"], "-bit exact intermediate"),
    ("unknown-node", {"c.toml": '[types.nodes]\nnope = "<±8,2>"\n'},
     ["design", "--config", "{d}/c.toml"], "unknown node 'nope'"),
    ("register-node", {"c.toml": '[types.nodes]\nv_m_prev = "<±8,2>"\n'},
     ["design", "--config", "{d}/c.toml"], "register"),
    ("margin-bits", {"c.toml": "[types.default]\nmargin_bits = 100\n"},
     ["design", "--config", "{d}/c.toml"], "margin_bits"),
    ("negative-mass", {"c.toml": "[plant]\nm_m = -0.035\n"},
     ["simulate", "--config", "{d}/c.toml"], "[plant].m_m"),
    ("nan", {"c.toml": "[controller]\nD = nan\n"}, ["simulate", "--config", "{d}/c.toml"],
     "not finite"),
    ("inf", {"c.toml": "[controller]\nk_p = inf\n"}, ["simulate", "--config", "{d}/c.toml"],
     "not finite"),
    ("ts-zero", {"c.toml": "[controller]\nTs = 0.0\n"}, ["simulate", "--config", "{d}/c.toml"],
     "[controller].Ts"),
    ("ts-negative", {"c.toml": "[controller]\nTs = -2e-5\n"},
     ["flow", "--config", "{d}/c.toml", "--out", "{d}/b"], "[controller].Ts"),
    ("delay-2", {"c.toml": "[controller]\ndelay_steps = 2\n"},
     ["simulate", "--config", "{d}/c.toml"], "delay_steps"),
    ("adc-bits", {"c.toml": "[sensors]\nadc_bits = 40\n"},
     ["simulate", "--config", "{d}/c.toml"], "adc_bits"),
    ("max-levels", {"c.toml": "[hardware]\nmax_levels = 1\n"},
     ["generate", "verilog", "--config", "{d}/c.toml", "--out", "{d}/g"], "max_levels"),
    ("clock", {"c.toml": "[hardware]\nclock_hz = 1000.0\n"},
     ["hw-report", "--config", "{d}/c.toml"], "clock_hz"),
    ("tolerance-table", {"c.toml": "[tolerance]\nadc = -1\n"},
     ["flow", "--config", "{d}/c.toml", "--out", "{d}/b"], "[tolerance].adc"),
    ("tolerance-key", {"c.toml": "[tolerance]\nposition = 1\n"},
     ["flow", "--config", "{d}/c.toml", "--out", "{d}/b"], "unknown key 'position'"),
    ("tolerance-cli", {}, ["flow", "--tolerance", "adc=two", "--out", "{d}/b"], "adc"),
    ("tolerance-cli-key", {}, ["flow", "--tolerance", "speed=1", "--out", "{d}/b"], "speed=1"),
    ("empty-trajectory", {"c.toml": "[scenarios.mine]\ntrajectory = []\n"},
     ["simulate", "--config", "{d}/c.toml"], "non-empty"),
    ("zero-duration", {"c.toml": "[scenarios.mine]\ntrajectory = [[0.0, 0.01]]\n"},
     ["simulate", "--config", "{d}/c.toml"], "duration"),
    ("bad-point", {"c.toml": '[scenarios.mine]\ntrajectory = [[0.1, "up"]]\n'},
     ["simulate", "--config", "{d}/c.toml"], "target"),
    ("wall-without-k", {"c.toml": f"[scenarios.mine]\n{TRAJ}\nx_w = 0.001\n"},
     ["simulate", "--config", "{d}/c.toml"], "K_e"),
    ("scenario-all", {"c.toml": f"[scenarios.all]\n{TRAJ}\n"},
     ["simulate", "--config", "{d}/c.toml"], "reserved"),
    ("axes-controller-list-length",
     {"c.toml": "[axes]\nn = 3\n[controller]\nm_m_nom = [0.035, 0.04]\n"},
     ["simulate", "--config", "{d}/c.toml"], "[controller].m_m_nom has 2 values but [axes] n = 3"),
    ("axes-controller-list-bad", {"c.toml": "[axes]\nn = 2\n[controller]\nm_s_nom = [0.035, -1]\n"},
     ["simulate", "--config", "{d}/c.toml"], "[controller].m_s_nom[1]"),
    ("controller-list-one-axis", {"c.toml": "[controller]\nm_s_nom = [0.035, 0.04]\n"},
     ["simulate", "--config", "{d}/c.toml"], "[controller].m_s_nom is a list but [axes] n = 1"),
    ("axes-list-length", {"c.toml": "[axes]\nn = 3\n[plant]\nm_s = [0.035, 0.04]\n"},
     ["simulate", "--config", "{d}/c.toml"], "[plant].m_s has 2 values but [axes] n = 3"),
    ("axes-table-per-axis", {"c.toml": '[controller]\nname = "ctl.py:build"\n[axes]\nn = 2\n'
                             "[plant]\nf_coulomb = [0.05, 0.1]\n", "ctl.py": AXIS_TABLE},
     ["generate", "verilog", "--config", "{d}/c.toml", "--out", "{d}/gen"],
     "differs from axis 0's at node fr_tab (its table's entries)"),
    ("axes-over-the-period", {"c.toml": "[axes]\nn = 40\n[hardware]\ndsp = 1\n"},
     ["generate", "vhdl", "--config", "{d}/c.toml", "--out", "{d}/gen"], "at most 30 axes fit"),
    ("arm-at-its-singularity", {"c.toml": '[axes]\nplant = "planar2"\n[arm]\nq2 = 0.0\n'},
     ["flow", "--config", "{d}/c.toml", "--out", "{d}/out"], "elbow's singularity"),
    ("arm-with-friction", {"c.toml": '[axes]\nplant = "planar2"\n[plant]\nf_coulomb = 0.1\n'},
     ["simulate", "--config", "{d}/c.toml"], "no joint friction model"),
    ("unknown-scenario", {}, ["simulate", "--scenario", "nope"], "unknown scenario 'nope'"),
    ("vectors-unknown-scenario", {}, ["vectors", "--scenario", "nope", "--out", "{d}/v"],
     "unknown scenario 'nope'"),
    ("missing-config", {}, ["simulate", "--config", "{d}/none.toml"], "not found"),
    ("vectors-missing", {}, ["verify", "c", "--vectors", "{d}/nothing"], "not found"),
    ("vectors-truncated", {"@vectors": "truncate"}, ["verify", "c", "--vectors", "{d}/vec"],
     "checksum"),
    ("vectors-garbled-meta", {"@vectors": "garble"}, ["verify", "c", "--vectors", "{d}/vec"],
     "meta.json"),
    ("vectors-foreign", {"@vectors": "foreign"}, ["verify", "c", "--vectors", "{d}/vec"],
     "not fxp-bilateral vector metadata"),
    ("vectors-other-design", {"c.toml": "[types.default]\nwl = 20\n"},
     ["verify", "c", "--vectors", str(VECTORS), "--config", "{d}/c.toml"],
     "vectors are for design"),
    ("out-is-a-file", {"g": "a file"}, ["generate", "c", "--out", "{d}/g"],
     "is a file"),
    ("out-unwritable", {}, ["generate", "c", "--out", "/proc/fxpb/g"], "/proc/fxpb"),
    ("trace-unwritable", {}, ["simulate", "--scenario", "free", "--trace", "/proc/x.csv"],
     "/proc/x.csv"),
    ("flow-foreign-folder", {"b/keep.txt": "mine"}, ["flow", "--out", "{d}/b"], "--force"),
    ("trace-format", {}, ["simulate", "--trace", "{d}/t.xyz"], "use a .csv or .npz"),
    ("plot-format", {}, ["simulate", "--plot", "{d}/p.jpg"], "PNG"),
    ("no-overwrite", {"c.toml": "keep"}, ["config", "init", "{d}/c.toml"], "--force"),
    ("hw-report-no-overwrite", {"h.json": "keep"}, ["hw-report", "--out", "{d}/h.json"],
     "--force"),
    ("ranges-no-overwrite", {"r.toml": "keep"}, ["ranges", "--out", "{d}/r.toml"], "--force"),
    ("unknown-target", {}, ["generate", "xyz", "--out", "{d}/g"], "unknown target 'xyz'"),
    ("verify-unknown-target", {}, ["verify", "xyz"], "unknown target 'xyz'"),
    ("quantize-type", {}, ["quantize", "1.5", "--type", "<±8>"], "cannot parse"),
    ("quantize-value", {}, ["quantize", "one", "--type", "<±8,2>"], "one"),
    ("missing-tool", {"@path": ""}, ["verify", "c", "--vectors", str(VECTORS)],
     "'gcc' not found"),
    ("missing-tool-hdl", {"@path": ""}, ["verify", "vhdl", "--vectors", str(VECTORS)],
     "'ghdl' not found"),
    ("dsp-negative", {}, ["generate", "verilog", "--dsp", "-1", "--out", "{d}/g"], "--dsp"),
    ("dsp-table", {"c.toml": "[hardware]\ndsp = -2\n"},
     ["generate", "verilog", "--config", "{d}/c.toml", "--out", "{d}/g"], "[hardware].dsp"),
    ("const-mult", {"c.toml": "[hardware]\nconst_mult = \"shift\"\n"},
     ["generate", "vhdl", "--config", "{d}/c.toml", "--out", "{d}/g"],
     "[hardware].const_mult = 'shift' is not a choice"),
    ("dsp-too-few-units", {"c.toml": "[hardware]\nclock_hz = 1.35e6\n"},
     ["generate", "verilog", "--dsp", "1", "--config", "{d}/c.toml", "--out", "{d}/g"],
     "smallest number of multiplier units that fits is 2"),
    ("trade-off-plot-alone", {}, ["hw-report", "--plot", "{d}/t.png"], "--trade-off"),
    ("sweep-wl-order", {}, ["sweep", "--wl", "20:10"], "--wl 20:10"),
    ("sweep-wl-syntax", {}, ["sweep", "--wl", "twelve"], "--wl twelve"),
    ("sweep-wl-65", {}, ["sweep", "--wl", "60:65"], "<= 64"),
    ("sweep-group", {}, ["sweep", "--group", "nope"], "--group nope: unknown group"),
    ("sweep-node", {}, ["sweep", "--node", "dac_m"], "--node dac_m: not a data node"),
    ("sweep-tolerance", {}, ["sweep", "--tolerance", "adc=-1"], "adc"),
    ("sweep-scenario", {}, ["sweep", "--scenario", "nope"], "unknown scenario 'nope'"),
    ("sweep-csv-no-overwrite", {"s.csv": "keep"}, ["sweep", "--csv", "{d}/s.csv"], "--force"),
    ("sweep-plot-format", {}, ["sweep", "--plot", "{d}/s.svg"], "PNG"),
    ("sweep-jobs", {}, ["sweep", "--jobs", "0"], "--jobs"),
    ("sweep-scheduler", {}, ["sweep", "--wl", "20:21", "--scheduler", "tcp://127.0.0.1:9"],
     "--scheduler tcp://127.0.0.1:9"),
    ("optimize-cost", {}, ["optimize", "--cost", "area", "--out", "{d}/o.toml"], "--cost"),
    ("optimize-no-overwrite", {"o.toml": "keep"}, ["optimize", "--out", "{d}/o.toml"],
     "--force"),
    ("optimize-tolerance", {}, ["optimize", "--tolerance", "dac=x", "--out", "{d}/o.toml"],
     "dac"),
    ("optimize-node", {}, ["optimize", "--node", "nope", "--out", "{d}/o.toml"],
     "--node nope"),
    ("optimize-out-folder", {}, ["optimize", "--out", "{d}/no/o.toml"], "does not exist"),
    ("analyze-bad-config", {"c.toml": "[controller]\nk_v = -1\n"},
     ["analyze", "--config", "{d}/c.toml"], "[controller].k_v"),
    ("analyze-plot-format", {}, ["analyze", "--plot", "{d}/s.svg"], "PNG"),
    ("analyze-no-overwrite", {"a.json": "keep"}, ["analyze", "--out", "{d}/a.json"],
     "--force"),
    ("analyze-bode-folder", {}, ["analyze", "--bode", "{d}/no/t.png"], "does not exist"),
    ("analyze-narrow-wl", {}, ["analyze", "--narrow-wl", "1"], "--narrow-wl"),
    ("controller-unknown", {}, ["design", "--controller", "lqr"], "controller 'lqr'"),
    ("controller-missing-file", {}, ["flow", "--controller", "{d}/none.py", "--out", "{d}/b"],
     "not found"),
    ("controller-cycle", {"cyc.py": CYCLE}, ["generate", "c", "--controller", "{d}/cyc.py",
                                            "--out", "{d}/g"], "cycle without a register"),
    ("controller-no-build", {"nob.py": "x = 1\n"}, ["simulate", "--controller",
                                                   "{d}/nob.py:make"], "no function make"),
    ("controller-config-name", {"c.toml": "[controller]\nname = 3\n"},
     ["design", "--config", "{d}/c.toml"], "[controller].name"),
    ("four-channel-key", {"c.toml": "[4ch]\nKp = 1\n"}, ["design", "--config", "{d}/c.toml"],
     "unknown key 'Kp' in [4ch]"),
    ("controller-c-keyword", {"kw.py": NAMED.format(a="t", b="int")},
     ["generate", "c", "--controller", "{d}/kw.py", "--out", "{d}/g"], "C target: node 't'"),
    ("controller-hdl-reserved", {"kw.py": NAMED.format(a="signal", b="pos_s")},
     ["generate", "vhdl", "--controller", "{d}/kw.py", "--out", "{d}/g"], "reserved word"),
    ("compare-unknown", {}, ["compare", "--controllers", "smc,lqr"], "controller 'lqr'"),
    ("compare-twice", {}, ["compare", "--controllers", "smc,smc"], "twice"),
    ("compare-plot-format", {}, ["compare", "--plot", "{d}/c.svg"], "PNG"),
    ("compare-no-overwrite", {"c.png": "keep"}, ["compare", "--plot", "{d}/c.png"], "--force"),
    ("compare-scenario", {}, ["compare", "--scenario", "moon"], "unknown scenario 'moon'"),
    ("code-other-design", {"@code": "other"},
     ["verify", "c", "--vectors", str(VECTORS), "--code", "{d}/gen"], "code is for design"),
    ("ap-types-without-header", {"apt/README": "no headers here"},
     ["verify", "hls", "--vectors", str(VECTORS), "--ap-types", "{d}/apt"], "no ap_fixed.h"),
    ("controller-wrong-field", {"bad.py": RAISES.format(expr="p.plant.fmax")},
     ["design", "--controller", "{d}/bad.py"], "p.plant fields: m_m, m_s, f_max"),
    ("controller-raises", {"bad.py": RAISES.format(expr="1.0 / (p.plant.m_m - p.plant.m_m)")},
     ["simulate", "--controller", "{d}/bad.py"], "bad.py:3 in build"),
    ("controller-reserved-at-load", {"kw.py": NAMED.format(a="int", b="pos_s")},
     ["design", "--controller", "{d}/kw.py"], "C target: node 'int'"),
    ("controller-relative-to-config", {"sub/c.toml": '[controller]\nname = "none.py"\n'},
     ["design", "--config", "{d}/sub/c.toml"], "sub/none.py not found"),
    ("simulate-tolerance", {}, ["simulate", "--engine", "fixed", "--tolerance", "dac=x"],
     "--tolerance: dac"),
    ("simulate-beyond", {}, ["simulate", "--engine", "fixed", "--tolerance", "beyond=2"],
     "--tolerance: beyond = 2 is a share of the steps"),
    ("tolerance-beyond-table", {"c.toml": "[tolerance]\nbeyond = 1.5\n"},
     ["simulate", "--config", "{d}/c.toml"], "[tolerance].beyond"),
    ("simulate-node-unknown", {}, ["simulate", "--trace", "{d}/t.csv", "--node", "u_x"],
     "--node u_x: the controller has no node 'u_x'"),
    ("simulate-node-no-trace", {}, ["simulate", "--node", "u_c"],
     "--node records into the trace file"),
]


def prepare(d: Path, files: dict[str, str]) -> dict[str, str]:
    env = {**os.environ}
    for name, text in files.items():
        if name == "@vectors":
            shutil.copytree(VECTORS, d / "vec")
            if text == "truncate":
                f = d / "vec" / "hard.txt"
                f.write_bytes(f.read_bytes()[:1000])
            elif text == "garble":
                (d / "vec" / "meta.json").write_text("{not json")
            else:
                (d / "vec" / "meta.json").write_text('{"format": "something else"}')
        elif name == "@path":
            env["PATH"] = str(d / "empty-bin")
            (d / "empty-bin").mkdir()
        elif name == "@code":
            c = d / "gen" / "c"
            c.mkdir(parents=True)
            (c / "fxpb_controller.h").write_text('#define FXPB_DESIGN_HASH "0123456789abcdef"\n')
        else:
            f = d / name
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text(text)
    return env


@pytest.mark.parametrize("files, args, needle", [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_gives_one_clear_line(files: dict[str, str], args: list[str], needle: str,
                                        tmp_path: Path) -> None:
    env = prepare(tmp_path, files)
    before = snapshot(tmp_path)
    argv = [a.replace("{d}", str(tmp_path)) for a in args]
    r = subprocess.run([exe(), *argv], capture_output=True, text=True, env=env, timeout=600,
                       cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert needle in err, err
    assert "Traceback" not in r.stdout + r.stderr
    assert snapshot(tmp_path) == before, "something was written or overwritten"


def test_the_table_covers_every_command() -> None:
    assert len(CASES) >= 40
    commands = {c[2][0] for c in CASES}
    assert {"simulate", "design", "generate", "verify", "vectors", "flow", "hw-report",
            "ranges", "quantize", "config", "sweep", "optimize", "analyze",
            "compare"} <= commands


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_an_interrupted_main_job_leaves_the_previous_outputs_intact(
        sig: int, tmp_path: Path) -> None:
    out = tmp_path / "build"
    env = {**os.environ}
    r = subprocess.run([exe(), "flow", "--out", str(out)], capture_output=True, text=True,
                       env=env, timeout=900)
    assert r.returncode == 0, r.stderr
    before = snapshot(out)
    # SIGINT at its default in the child (a job a shell started in the background inherits
    # it ignored, and Python then keeps ignoring it)
    p = subprocess.Popen([exe(), "flow", "--out", str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # wait until it writes its temporary folder (mid-job), then interrupt it
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(
            q.name.startswith(".build.") for q in tmp_path.iterdir()):
        time.sleep(0.05)
    time.sleep(1.0)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0
    assert "Traceback" not in err
    assert snapshot(out) == before  # the previous outputs, complete and unchanged
    if sig != signal.SIGKILL:  # the run cleaned up after itself
        assert [q.name for q in tmp_path.iterdir()] == ["build"]
        assert "error: aborted" in err
    else:  # its half-written folder is left; the next run's lock holder removes it
        from fxp_bilateral import fileio

        assert any(q.name.startswith(".build.") for q in tmp_path.iterdir())
        with fileio.folder_lock(out):  # what the next run into build/ does first
            fileio.remove_stale(out)
        assert [q.name for q in tmp_path.iterdir()] == ["build"]
