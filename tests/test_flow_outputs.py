"""The main job's outputs, run once: every JSON key of it and of every ``--json`` command is
defined in docs/reference.md, the parameter reference is what the dataclasses say, the stages
hand objects to each other (no file is read back), ``report.html`` renders in a real headless
browser, and the default folders of ``vectors``, ``generate`` and ``verify`` work after it."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import markupsafe
import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral import paramdoc
from fxp_bilateral.api import Verification
from fxp_bilateral.cli.main import cli
from fxp_bilateral.controllers import BUILTIN, build_graph
from fxp_bilateral.flow import FlowResult
from fxp_bilateral.params import Params
from fxp_bilateral.targets.base import SetResult
from fxp_bilateral.toolchain import locate_ap_types

from .conftest import need_tool

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "docs" / "reference.md"


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, list(args))
    return r.exit_code, r.stdout, r.stderr


@pytest.fixture(scope="module")
def flow(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[FlowResult, list[Path]]]:
    """``flow`` into a fresh folder, recording every file the run reads."""
    from fxp_bilateral import api

    out = tmp_path_factory.mktemp("flow") / "build"
    reads: list[Path] = []
    orig_text, orig_bytes = Path.read_text, Path.read_bytes

    def read_text(self: Path, *a: Any, **k: Any) -> str:
        reads.append(self)
        return orig_text(self, *a, **k)

    def read_bytes(self: Path) -> bytes:
        reads.append(self)
        return orig_bytes(self)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Path, "read_text", read_text)
        mp.setattr(Path, "read_bytes", read_bytes)
        res = api.flow(api.load(), out)
    yield res, reads


# --- the stages hand objects to each other ----------------------------------------------------

def test_the_stages_return_typed_results_and_read_no_file_back(
        flow: tuple[FlowResult, list[Path]]) -> None:
    res, reads = flow
    out = res.out
    assert res.verdict.ok and res.fixed_sim.verdict is res.verdict
    assert res.analysis is not None
    assert res.hw is not None or shutil.which("yosys") is None
    # the files are the objects' JSON, byte for byte
    assert json.loads((out / "metrics_fixed.json").read_text()) == res.fixed_sim.to_json()
    assert json.loads((out / "design.json").read_text()) == res.design.to_json()
    assert json.loads((out / "verdict.json").read_text()) == res.verdict.to_json()
    assert json.loads((out / "compare.json").read_text()) == res.comparison.to_json()
    assert (out / "summary.txt").read_text() == res.summary + "\n"
    assert {f"vectors/{n}" for n in res.vectors.files} <= set(res.files)
    # nothing of the output folder was read back, but the figures the page embeds
    tmp = {p for p in reads if p.parent.name.startswith(".build.") or
           any(q.name.startswith(".build.") for q in p.parents)}
    assert tmp and {p.suffix for p in tmp} == {".png"}, sorted(map(str, tmp))
    # the fixed traces are arrays of the run
    t = res.fixed_sim.traces["hard"]
    assert isinstance(t.x_m, np.ndarray) and t.x_m.shape == (140_000,)
    assert t.metrics["steps"] == 140_000


# --- every key defined ------------------------------------------------------------------------

def defined_names() -> set[str]:
    """Every word inside backticks in docs/reference.md (a key, or a part of a dotted key)."""
    doc = REFERENCE.read_text(encoding="utf-8")
    words: set[str] = set()
    for span in re.findall(r"`([^`\n]+)`", doc):
        words |= set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", span))
    return words


def data_names() -> set[str]:
    """Keys that are data, not names the reference defines: scenarios, nodes, controllers,
    vector sets, quoted frequencies."""
    import dataclasses

    names = {"free", "soft", "hard", "stress", "1", "10", "100", *BUILTIN}
    for c in BUILTIN:
        p = Params()
        p = dataclasses.replace(p, controller=dataclasses.replace(p.controller, name=c))
        names |= {n.name for n in build_graph(p)}
    return names


def undefined_keys(data: object, skip: set[str], defined: set[str], where: str = ""
                   ) -> list[str]:
    out = []
    if isinstance(data, dict):
        for k, v in data.items():
            if k not in skip and k not in defined:
                out.append(f"{where}.{k}")
            out += undefined_keys(v, skip, defined, f"{where}.{k}")
    elif isinstance(data, list):
        for v in data:
            out += undefined_keys(v, skip, defined, f"{where}[]")
    return out


def test_every_json_key_of_the_main_job_and_of_every_json_command_is_defined(
        flow: tuple[FlowResult, list[Path]], tmp_path: Path) -> None:
    res, _ = flow
    out = res.out
    outputs: dict[str, object] = {}
    for f in sorted(out.rglob("*.json")):
        outputs[str(f.relative_to(out))] = json.loads(f.read_text())
    assert {"metrics_float.json", "metrics_fixed.json", "design.json", "analysis.json",
            "compare.json", "verdict.json", "vectors/meta.json"} <= set(outputs)
    commands = [
        ("simulate", "--engine", "fixed", "--scenario", "free", "--json"),
        ("quantize", "-0.3", "--type", "<±8,2>", "--json"),
        ("sweep", "--wl", "24:25", "--scenario", "free", "--json"),
        ("optimize", "--node", "v_m", "--scenario", "free", "--json", "--out",
         str(tmp_path / "o.toml")),
        ("analyze", "--narrow-wl", "20", "--json"),
        ("compare", "--scenario", "free", "--json"),
        ("design", "--json"),
    ]
    if shutil.which("gcc"):
        commands.append(("verify", "c", "--vectors", str(out / "vectors"), "--code",
                         str(out / "generated"), "--json"))
    for args in commands:
        code, text, err = run(*args)
        assert code == 0, (args, err)
        outputs[" ".join(args[:2])] = json.loads(text)
    if res.hw is not None:  # hw-report --json and --trade-off --json print these objects
        from fxp_bilateral.api import TradeOff

        outputs["hw-report --json"] = res.hw.to_json()
        outputs["hw-report --trade-off --json"] = TradeOff((res.hw,)).to_json()
    ap = locate_ap_types()
    if ap is not None:  # verify --json of the HLS C++ names its headers
        outputs["verify hls --json"] = Verification(
            (SetResult("hls", "g++", "free", True, 1, 1, "PASS"),), ap).to_json()
    defined, skip = defined_names(), data_names()
    missing = {name: undefined_keys(data, skip, defined) for name, data in outputs.items()}
    missing = {k: v for k, v in missing.items() if v}
    assert not missing, missing


def test_the_key_check_can_fail() -> None:
    defined = defined_names()
    assert "adc_saturated_steps" in defined and "hdl_units" in defined
    assert undefined_keys({"scenarios": {"free": {"not_a_documented_key": 1}}},
                          {"free"}, defined) == [".scenarios.free.not_a_documented_key"]


def test_the_parameter_reference_is_generated_from_the_dataclasses() -> None:
    doc = REFERENCE.read_text(encoding="utf-8")
    assert paramdoc.replaced(doc) == doc, \
        "docs/reference.md's parameters are stale: python -m fxp_bilateral.paramdoc --write"
    section = paramdoc.section()
    for _, _, cls in paramdoc.TABLES:
        for f in cls.__dataclass_fields__.values():
            if (f.name != "name" or cls.__name__ != "Scenario") and \
                    (cls, f.name) not in paramdoc.INTERNAL:
                assert f"| `{f.name}` |" in section, (cls.__name__, f.name)
    assert "| `p.LSB_x` | m |" in section and "| `f_max` | `3.6` | N |" in section


# --- report.html in a real browser -------------------------------------------------------------

PROBE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var p = document.createElement('pre');
  p.id = 'probe';
  p.textContent = JSON.stringify({
    images: imgs.map(function (i) { return [i.naturalWidth, i.naturalHeight, i.complete]; }),
    sections: Array.prototype.map.call(document.querySelectorAll('section'),
      function (s) { return [s.id, s.getBoundingClientRect().height]; }),
    rows: document.querySelectorAll('#design table tr').length
  });
  document.body.appendChild(p);
});
</script>"""


def chromium(*args: str, tmp: Path) -> subprocess.CompletedProcess[str]:
    exe = need_tool("chromium")
    return subprocess.run(
        [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--host-resolver-rules=MAP * ~NOTFOUND", f"--user-data-dir={tmp / 'profile'}",
         *args], capture_output=True, text=True, timeout=180)


def test_report_html_renders_its_sections_and_images_in_headless_chromium(
        flow: tuple[FlowResult, list[Path]], tmp_path: Path) -> None:
    res, _ = flow
    page = (res.out / "report.html").read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)=["']?(https?:|//)""", page)  # nothing from a network
    assert page.count('src="data:image/png;base64,') == 5
    # was: the verdict line three times at the top (banner, verdict text, summary)
    assert page.count(str(markupsafe.escape(res.verdict.line()))) == 1
    # a copy with a probe that writes what the browser laid out into the DOM
    probe = res.out / "probe.html"
    probe.write_text(page.replace("default-src 'none';", "default-src 'none'; script-src "
                                  "'unsafe-inline';").replace("</body>", PROBE + "</body>"),
                     encoding="utf-8")
    try:
        r = chromium("--virtual-time-budget=10000", "--dump-dom", probe.as_uri(), tmp=tmp_path)
        assert r.returncode == 0, r.stderr[-2000:]
        m = re.search(r'<pre id="probe">(.*?)</pre>', r.stdout, re.S)
        assert m is not None, r.stdout[-2000:]
        info = json.loads(m.group(1).replace("&quot;", '"'))
    finally:
        probe.unlink()
    assert len(info["images"]) == 5
    assert all(w > 300 and h > 200 and done for w, h, done in info["images"]), info
    ids = [s for s, _ in info["sections"]]
    assert ids == ["verdict", "fig7", "design", "stability", "compare", "hardware",
                   "verification", "coverage", "files"], ids
    assert all(h > 50 for _, h in info["sections"]), info
    assert info["rows"] >= len([n for n in res.design.nodes if n.op != "const"])
    shot = tmp_path / "report.png"
    r = chromium(f"--screenshot={shot}", "--window-size=1280,3000", (res.out / "report.html")
                 .as_uri(), tmp=tmp_path)
    assert r.returncode == 0 and shot.is_file(), r.stderr[-2000:]
    import matplotlib.image

    img = matplotlib.image.imread(shot)[:, :, :3]
    assert img.shape[:2] == (3000, 1280)
    dark = (img.mean(axis=2) < 0.5).mean()
    colourful = (img.std(axis=2) > 0.1).mean()
    assert 0.01 < dark < 0.5 and colourful > 0.005, (dark, colourful)  # text and figures


def test_report_html_lists_a_verification_and_marks_a_failure(
        flow: tuple[FlowResult, list[Path]], tmp_path: Path) -> None:
    import dataclasses

    from fxp_bilateral.report_html import render_report

    res, _ = flow
    checks = Verification((SetResult("c", "gcc", "soft", True, 140000, 140000, "PASS"),
                           SetResult("vhdl", "ghdl", "soft", False, 0, 140000,
                                     "FAIL soft.txt: step 17 dac_m")))
    page = render_report(dataclasses.replace(res, verification=checks), res.out)
    assert "MISMATCH: FAIL soft.txt: step 17 dac_m" in page
    assert 'class="verdict fail"' in page and "bit-exact" in page
    assert 'class="verdict pass"' in (res.out / "report.html").read_text()


# --- the default folders after the main job -----------------------------------------------------

def test_vectors_generate_and_verify_use_their_default_folders_after_flow(
        flow: tuple[FlowResult, list[Path]], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    res, _ = flow
    shutil.copytree(res.out, tmp_path / "build", symlinks=True)  # as flow left it
    monkeypatch.chdir(tmp_path)
    code, _, err = run("vectors", "--scenario", "free")
    assert code == 0, err
    sets = json.loads((tmp_path / "build" / "vectors" / "meta.json").read_text())["sets"]
    assert {"free", "stress"} <= sets.keys() and all(
        n in ("free", "stress") or sets[n]["kind"] == "directed" for n in sets)
    code, _, err = run("generate", "all")
    assert code == 0, err
    if shutil.which("gcc"):
        code, out, err = run("verify", "c")
        assert code == 0 and f"all passed: {len(sets)} runs" in out, (out, err)
