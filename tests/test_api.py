"""The Python API: docs/api.md's worked example runs as written, results are data, and bad
input raises UserError with the message the command line prints."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral import api
from fxp_bilateral.cli.main import cli

from .conftest import need_tool

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "api.md"


def blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


def test_the_worked_example_of_docs_api_md_runs(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    need_tool("gcc")
    code = blocks()
    assert len(code) >= 5
    monkeypatch.chdir(tmp_path)
    scope: dict[str, object] = {"__name__": "api_md"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for k, block in enumerate(code):
            exec(compile(block, f"docs/api.md block {k + 1}", "exec"), scope)
    text = out.getvalue()
    assert "12000.0 7.62939453125e-07" in text
    assert "unknown scenario 'moon'; choose one of: free, soft, hard, all" in text
    assert "all passed" not in text and "pass   c" in text  # the table of verify c
    assert (tmp_path / "build" / "generated" / "c" / "fxpb_controller.c").is_file()
    assert (tmp_path / "stiffness.png").read_bytes()[:4] == b"\x89PNG"
    assert "[types.nodes]" in (tmp_path / "optimized.toml").read_text()


def test_simulation_traces_are_the_engine_s_arrays() -> None:
    p = api.load()
    sim = api.simulate(p, "free", engine="fixed")
    t = sim.traces["free"]
    r = t.run
    assert r.codes is not None and r.dac is not None and r.phys is not None
    assert np.array_equal(t.code_m, r.codes[:, 0]) and np.array_equal(t.dac_s, r.dac[:, 1])
    assert np.array_equal(t.f_e, r.phys[:, 3])
    assert np.array_equal(t.f_m, r.dac[:, 0] * p.cfg.params.LSB_f)
    assert t.t[1] == p.cfg.params.controller.Ts and len(t.t) == 125_000
    j = sim.to_json()
    assert j["engine"] == "fixed" and j["design_hash"] == p.design.hash
    assert j["verdict"] == sim.verdict.to_json()  # type: ignore[union-attr]
    assert api.simulate(p, "free").traces["free"].run is sim.reference["free"].run  # type: ignore[index]


@pytest.mark.parametrize("call, argv", [
    (lambda p: api.simulate(p, "moon"), ["simulate", "--scenario", "moon"]),
    (lambda p: api.simulate(p, tolerance="speed=1", engine="fixed"),
     ["simulate", "--engine", "fixed", "--tolerance", "speed=1"]),
    (lambda p: api.generate(p, "xyz"), ["generate", "xyz"]),
    (lambda p: api.verify(p, "c", vectors_dir=Path("/nonexistent/v")),
     ["verify", "c", "--vectors", "/nonexistent/v"]),
    (lambda p: api.sweep(p, "20:10"), ["sweep", "--wl", "20:10"]),
    (lambda p: api.sweep(p, nodes=["dac_m"]), ["sweep", "--node", "dac_m"]),
    (lambda p: api.compare(p, ["smc", "smc"]), ["compare", "--controllers", "smc,smc"]),
    (lambda p: api.optimize(p, cost="area"), None),
    (lambda p: api.load("/nonexistent/c.toml"), ["simulate", "--config", "/nonexistent/c.toml"]),
    (lambda p: api.load(controller="lqr"), ["design", "--controller", "lqr"]),
    (lambda p: api.quantize("1.5", "<±8>"), ["quantize", "1.5", "--type", "<±8>"]),
])
def test_the_api_raises_the_command_line_s_message(call: object, argv: list[str] | None
                                                   ) -> None:
    with pytest.raises(api.UserError) as e:
        call(api.load())  # type: ignore[operator]
    msg = str(e.value)
    assert "\n" not in msg
    if argv is not None:
        r = CliRunner().invoke(cli, argv)
        assert r.exit_code == 2 and r.stderr == f"error: {msg}\n", (r.stderr, msg)


def test_results_are_written_only_where_asked_and_never_over_a_file(tmp_path: Path) -> None:
    p = api.load()
    g = api.generate(p, "c")
    assert g.folder is None and "fxpb_controller.c" in g.files["c"]
    (tmp_path / "f.png").write_text("mine")
    with pytest.raises(api.UserError, match="--force"):
        api.simulate(p, "free").plot(tmp_path / "f.png")
    assert (tmp_path / "f.png").read_text() == "mine"
    with pytest.raises(api.UserError, match="PNG"):
        api.simulate(p, "free").plot(tmp_path / "f.svg")
