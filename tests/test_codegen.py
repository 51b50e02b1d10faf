"""Generated C and HLS C++: bit-exact on the golden vectors with the real compilers.

The default design is checked on every committed vector set (SPEC §6-7); another design with
narrow wrap/truncate types is checked against the Python model on its stress set; every
testbench is shown failing on a corrupted vector.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import load_config
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.pipeline import Pipeline, design_for
from fxp_bilateral.regenerate import expected_outputs, stale_files
from fxp_bilateral.targets.registry import target as target_class
from fxp_bilateral.targets.vectors import read_meta
from fxp_bilateral.targets.verify import required_tools, run_set, verify, write_target
from fxp_bilateral.targets.writer import render_target

from .conftest import need_ap_types, need_tool
from .helpers import NARROW, WIDE, write_stress_vectors

ROOT = Path(__file__).resolve().parents[1]
VECTORS = ROOT / "vectors"
TARGETS = ["c", "hls"]


def tools_for(target: str) -> Path | None:
    need_tool("gcc" if target == "c" else "g++")
    return need_ap_types() if target == "hls" else None


@pytest.mark.parametrize("target", TARGETS)
def test_default_design_passes_every_committed_vector_set(target: str) -> None:
    ap = tools_for(target)
    res = verify(Pipeline(), [target], VECTORS, ap_types=ap, sanitize=(target == "c"))
    meta = read_meta(VECTORS)
    tool = {"c": "gcc", "hls": "g++"}[target]
    expect = {(target, tool, n, s["steps"]) for n, s in meta["sets"].items()}
    if target == "c":  # the sanitizer runs the open-loop sets: stress and directed
        expect |= {("c", "gcc-sanitize", n, s["steps"]) for n, s in meta["sets"].items()
                   if s["kind"] in ("stress", "directed")}
    assert {(r.target, r.tool, r.vector_set, r.steps) for r in res} == expect
    assert all(r.passed for r in res), [r.message for r in res if not r.passed]
    assert {"free", "soft", "hard", "stress", "directed"} <= set(meta["sets"])


@pytest.mark.parametrize("target", TARGETS)
def test_testbench_fails_on_a_corrupted_vector(target: str, corrupted: dict[str, Path],
                                               tmp_path: Path) -> None:
    ap = tools_for(target)
    write_target(Pipeline(), target, tmp_path / "src")
    tb = target_class(target).testbenches()[0]
    cmd = tb.build(tmp_path / "src", tmp_path, required_tools([target], ap_types=ap))
    good = run_set(cmd, tb, target, "stress", VECTORS / "stress.txt", 20000, None)
    assert good.passed
    for kind in ("dac", "flag"):
        r = subprocess.run([*cmd, str(corrupted[kind])], capture_output=True, text=True)
        assert r.returncode == 1, r.stdout
        assert "FAIL" in r.stdout and "step 1234" in r.stdout
    r = subprocess.run([*cmd, str(corrupted["malformed"])], capture_output=True, text=True)
    assert r.returncode == 2 and "malformed" in r.stdout
    r = subprocess.run([*cmd, str(tmp_path / "missing.txt")], capture_output=True, text=True)
    assert r.returncode == 2


@pytest.fixture(scope="module")
def narrow_vectors(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    base = load_config(None)
    pipe = Pipeline(dataclasses.replace(base, types=NARROW, source="narrow"))
    out = tmp_path_factory.mktemp("narrow") / "vectors"
    write_stress_vectors(pipe, out)
    return pipe, out


@pytest.mark.parametrize("target", TARGETS)
def test_another_design_agrees_with_the_model_overflow_flags_included(
        target: str, narrow_vectors: tuple[object, Path]) -> None:
    ap = tools_for(target)
    cfg, vec = narrow_vectors
    meta = read_meta(vec)
    counts = meta["sets"]["stress"]["overflow_counts"]
    assert len(counts) >= 5  # many nodes overflow (wrap and saturate) on the stress set
    lines = (vec / "stress.txt").read_text().splitlines()
    flags = [int(line.split()[4], 16) for line in lines]
    assert flags[-1] != 0 and flags[0] != flags[-1]  # the sticky flags change during the set
    res = verify(cfg, [target], vec, ap_types=ap)  # type: ignore[arg-type]
    assert [r.passed for r in res] == [True] and res[0].steps == 20000


def test_generated_c_is_deterministic_and_carries_no_paths_or_times() -> None:
    pipe = Pipeline()
    d = pipe.design
    a = render_target(pipe.netlist, pipe.target_options, "c")
    other = Pipeline()
    b = render_target(other.netlist, other.target_options, "c")
    assert a == b
    for name, data in a.items():
        text = data.decode()
        assert str(ROOT) not in text and "/tmp" not in text, name
        assert d.hash in text or name != "fxpb_controller.h"
        for forbidden in ("float", "double"):
            if name == "fxpb_controller.c":
                assert forbidden not in text.replace("float64", "")


def test_verify_rejects_mismatched_or_broken_inputs(tmp_path: Path) -> None:
    cfg = Pipeline()
    other = Pipeline(dataclasses.replace(cfg.cfg, types=NARROW))
    with pytest.raises(UserError, match="vectors are for design"):
        verify(other, ["c"], VECTORS)
    vec = tmp_path / "v"
    shutil.copytree(VECTORS, vec)
    (vec / "hard.txt").write_text("0 0 0 0 0\n")
    with pytest.raises(UserError, match="checksum"):
        verify(cfg, ["c"], vec)
    (vec / "hard.txt").unlink()
    with pytest.raises(UserError, match="missing"):
        verify(cfg, ["c"], vec)
    (vec / "meta.json").write_text("{not json")
    with pytest.raises(UserError, match="malformed"):
        verify(cfg, ["c"], vec)
    with pytest.raises(UserError, match="not found"):
        verify(cfg, ["c"], tmp_path / "nothing")


def test_verify_cli_names_a_missing_tool(tmp_path: Path) -> None:
    env = {**os.environ, "PATH": str(tmp_path)}  # no gcc on this PATH
    r = CliRunner(env=env).invoke(cli, ["verify", "c", "--vectors", str(VECTORS)])
    assert r.exit_code == 2
    assert "'gcc' not found" in r.stderr and "apt-get install gcc" in r.stderr


def test_verify_cli_on_a_users_generated_folder(tmp_path: Path) -> None:
    need_tool("gcc")
    r = CliRunner().invoke(cli, ["generate", "c", "--out", str(tmp_path / "gen")])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(cli, ["verify", "c", "--vectors", str(VECTORS), "--code",
                                 str(tmp_path / "gen"), "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["passed"] and len(data["results"]) == len(read_meta(VECTORS)["sets"])
    # a user's edit (k_p off by one LSB): the hash check still passes, the vectors catch it
    c = tmp_path / "gen" / "c" / "fxpb_controller.c"
    text = c.read_text()
    bad = text.replace("#define FXPB_K_k_p INT64_C(96000)", "#define FXPB_K_k_p INT64_C(96001)")
    assert bad != text
    c.write_text(bad)
    r = CliRunner().invoke(cli, ["verify", "c", "--vectors", str(VECTORS), "--code",
                                 str(tmp_path / "gen")])
    assert r.exit_code == 1 and "MISMATCH" in r.stdout


def test_committed_outputs_are_fresh_and_small(tmp_path: Path) -> None:
    """Drift check (edalize-style golden files): regenerate in memory and compare; the check
    itself is shown failing on a one-byte change and on a stray file."""
    exp = expected_outputs()
    assert stale_files(ROOT, exp) == [], "stale: run `fxp-bilateral regenerate` in the repo root"
    total = sum(p.stat().st_size for p in VECTORS.iterdir())
    assert total <= 16 * 2**20
    copy = tmp_path / "repo"
    for folder in ("generated", "vectors"):
        shutil.copytree(ROOT / folder, copy / folder)
    assert stale_files(copy, exp) == []
    f = copy / "generated" / "c" / "fxpb_controller.c"
    f.write_bytes(f.read_bytes().replace(b"INT64_C(96000)", b"INT64_C(96001)", 1))
    (copy / "vectors" / "extra.txt").write_text("x")
    assert stale_files(copy, exp) == ["generated/c/fxpb_controller.c", "vectors/extra.txt"]


def test_vector_flags_follow_the_model() -> None:
    """Sticky flags in the files equal the model's first-overflow steps (stress set)."""
    from fxp_bilateral.engines.sim import open_loop

    cfg = load_config(None)
    d = design_for(cfg)
    lines = (VECTORS / "stress.txt").read_text().split("\n")[:-1]
    arr = np.array([[int(x) for x in line.split()[:4]] for line in lines])
    flags = [int(line.split()[4], 16) for line in lines]
    out, OC, OF, _ = open_loop(d, [arr[:, :2].astype(np.int32)])
    assert np.array_equal(out[0], arr[:, 2:])
    for j, k0 in enumerate(OF[0]):
        bits = [(f >> j) & 1 for f in flags]
        if k0 < 0:
            assert not any(bits)
        else:
            assert bits.index(1) == k0 and all(bits[k0:])


def test_wide_design_uses_int128_only_where_needed_and_stays_exact(tmp_path: Path) -> None:
    """Products beyond 64 bits: __int128 in C (sanitizer-clean), Python ints in the model."""
    need_tool("gcc")
    base = Pipeline()
    default_c = render_target(base.netlist, base.target_options, "c")
    assert b"__int128" not in default_c["fxpb_controller.c"] + default_c["fxpb_controller.h"]
    pipe = Pipeline(dataclasses.replace(base.cfg, types=WIDE, source="wide"))
    d = pipe.design
    assert not lower(d).fits_int64 and lower(d).max_work_bits > 64
    wide_c = render_target(pipe.netlist, pipe.target_options, "c")
    assert b"__extension__ typedef __int128 fxpb_i128;" in wide_c["fxpb_controller.h"]
    vec = tmp_path / "v"
    write_stress_vectors(pipe, vec)
    res = verify(pipe, ["c"], vec, sanitize=True)
    assert [(r.tool, r.passed, r.steps) for r in res] == [("gcc", True, 20000),
                                                         ("gcc-sanitize", True, 20000)]
