"""Controllers as data: the builder's checks, the loader's errors, the 4-channel controller's
physics, and no controller name anywhere downstream of the graph."""

from __future__ import annotations

import ast
import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from fxp_bilateral.controllers import BUILTIN, GraphBuilder, GraphError, Op, build_graph
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import load_config
from fxp_bilateral.params import Params

from .test_physics import X_M, X_S, pick, prony, sim

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "fxp_bilateral"
#: everything downstream of the graph: it must serve any controller
GENERIC = [PKG / d for d in ("engines", "netlist", "targets", "fixedpoint", "explore",
                             "analysis")] + [ROOT / "templates"]
#: the teleoperator's own signals (plant, SPEC §1): the plant model may name them
PLANT_SIGNALS = {"x_m", "x_s", "v_m", "v_s", "f_m", "f_s", "f_h", "f_e"}
EXAMPLE = ROOT / "docs" / "examples" / "pd_controller.py"


def controller_words() -> set[str]:
    """Every node name of every built-in controller, and the controllers' own names."""
    words = {"smc", "4ch", "sliding", "fourch", "four_channel"}
    for name in BUILTIN:
        p = dataclasses.replace(Params(), controller=dataclasses.replace(
            Params().controller, name=name))
        words |= {n.name for n in build_graph(p)}
    return words - PLANT_SIGNALS


def texts_to_search(path: Path) -> list[str]:
    """Templates: the whole text. Python: its string literals but docstrings (names looked
    up by code, or written into files, are string literals); comments, docstrings and
    identifiers may name anything."""
    text = path.read_text(encoding="utf-8")
    if path.suffix != ".py":
        return [text]
    tree = ast.parse(text)
    docs = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) and \
                isinstance(body[0].value, ast.Constant):
            docs.add(id(body[0].value))  # docstrings describe; they look nothing up
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def find_names(words: set[str], roots: list[Path]) -> list[str]:
    pat = re.compile(r"(?<![A-Za-z0-9_])(" + "|".join(sorted(map(re.escape, words),
                                                              key=len, reverse=True))
                     + r")(?![A-Za-z0-9_])")
    hits = []
    for root in roots:
        files = [root] if root.is_file() else sorted(
            f for f in root.rglob("*") if f.is_file() and f.suffix in (".py", ".j2"))
        for f in files:
            for t in texts_to_search(f):
                for m in pat.finditer(t):
                    rel = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
                    hits.append(f"{rel}: {m.group(1)}")
    return hits


def test_no_controller_name_downstream_of_the_graph() -> None:
    hits = find_names(controller_words(), [r for r in GENERIC if r.exists()])
    assert hits == [], "controller names outside the controllers:\n" + "\n".join(hits)


def test_the_name_check_can_fail(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text('def f(nl):\n    return nl["inv_Ts"]  # looks a constant up by name\n')
    tpl = tmp_path / "bad.j2"
    tpl.write_text("*dac_m = x;\n")
    ok = tmp_path / "ok.py"
    ok.write_text('# comments may say fh_hat\nfh_hat = 1\nphys = ("x_m", "v_s")\n')
    words = controller_words()
    assert find_names(words, [bad]) == [f"{bad}: inv_Ts"]
    assert find_names(words, [tpl]) == [f"{tpl}: dac_m"]
    assert find_names(words, [ok]) == []


# --------------------------------------------------------------------------------------------
# The builder and the loader refuse malformed controllers, one clear line each
# --------------------------------------------------------------------------------------------
def _pair(b: GraphBuilder) -> None:
    b.input("a", 16)
    b.input("c", 16)
    b.const("k", 2.0)


def test_builder_orders_operations_and_refuses_a_cycle_without_a_register() -> None:
    b = GraphBuilder()
    _pair(b)
    b.output("y", Op.MUL, "k", "t", bits=16)  # written before its operand: reordered
    b.op("t", Op.ADD, "a", "c")
    b.output("z", Op.NEG, "a", bits=16)
    g = b.build(["y", "z"])
    order = [n.name for n in g]
    assert order.index("t") < order.index("y")
    b = GraphBuilder()
    _pair(b)
    b.op("p", Op.ADD, "a", "q")
    b.op("q", Op.MUL, "k", "p")
    b.output("y", Op.NEG, "q", bits=16)
    with pytest.raises(GraphError, match=r"cycle without a register: (p -> q -> p|q -> p -> q)"):
        b.build(["y"])
    b = GraphBuilder()  # the same loop through a register is fine
    _pair(b)
    b.delay("q_prev", "q")
    b.op("p", Op.ADD, "a", "q_prev")
    b.op("q", Op.MUL, "k", "p")
    b.output("y", Op.NEG, "q", bits=16)
    assert len(b.build(["y"])) == 7


@pytest.mark.parametrize("make, message", [
    (lambda b: b.op("x", "div", "a", "c"),
     "unknown op 'div'; valid ops: add, sub, neg, mul, clamp, abs, sign, min, max, select, lt, le, "
     "gt, ge, eq, ne, and, or, not"),
    (lambda b: b.const("inf", math.inf), "constant inf = inf: not finite"),
    (lambda b: b.const("nan", float("nan")), "constant nan = nan: not finite"),
    (lambda b: b.const("huge", 1e300), "outside 2^-100..2^100"),
    (lambda b: b.op("x", Op.ADD, "a"), "add takes 2 operands, got 1"),
    (lambda b: b.op("K", Op.ADD, "a", "c"), "node K is defined twice"),
    (lambda b: b.op("bad__name", Op.ADD, "a", "c"), "is not an identifier"),
    (lambda b: b.input("w", 40), "an I/O code has 2 to 32 bits"),
])
def test_builder_refuses(make: object, message: str) -> None:
    b = GraphBuilder()
    _pair(b)
    with pytest.raises(GraphError, match=re.escape(message)):
        make(b)  # type: ignore[operator]


def test_builder_refuses_missing_or_wrong_outputs() -> None:
    b = GraphBuilder()
    _pair(b)
    b.op("t", Op.ADD, "a", "c")
    with pytest.raises(GraphError, match="no outputs"):
        b.build([])
    with pytest.raises(GraphError, match="output u is not a node"):
        b.build(["u"])
    with pytest.raises(GraphError, match="output t is not an output code"):
        b.build(["t"])
    b.output("y", Op.NEG, "t", bits=16)
    b.op("v", Op.ADD, "a", "nowhere")
    with pytest.raises(GraphError, match="node v: unknown operand nowhere"):
        b.build(["y"])
    b = GraphBuilder()
    _pair(b)
    b.const("neg", -1.0)
    b.op("c1", Op.CLAMP, "a", "neg")
    b.output("y", Op.NEG, "c1", bits=16)
    with pytest.raises(GraphError, match="the limit of a clamp must be a positive constant"):
        b.build(["y"])


def _module(tmp_path: Path, body: str) -> str:
    f = tmp_path / "ctrl.py"
    f.write_text("from fxp_bilateral.controllers import GraphBuilder, Op\n" + body)
    return f"{f}:build"


@pytest.mark.parametrize("body, message", [
    ("x = 1\n", "the module has no function build(params)"),
    ("raise RuntimeError('boom')\n", "importing"),
    ("def build(p):\n    return 42\n", "returned int, not a Graph"),
    ("def build(p):\n    raise KeyError('k_q')\n", "build() failed (KeyError"),
    ("TITLE = 'two\\nlines'\ndef build(p):\n    pass\n", "TITLE must be one line"),
    ("def build(p):\n    b = GraphBuilder()\n    b.input('a', 16)\n"
     "    b.output('y', Op.NEG, 'a', bits=16)\n    return b.build(['y'])\n",
     "the teleoperator needs 2 inputs"),
    ("def build(p):\n    b = GraphBuilder()\n    b.input('a', 16)\n    b.input('c', 12)\n"
     "    b.output('y', Op.NEG, 'a', bits=16)\n    b.output('z', Op.NEG, 'c', bits=16)\n"
     "    return b.build(['y', 'z'])\n", "input c has 12 bits but [sensors] adc_bits = 16"),
    ("def build(p):\n    b = GraphBuilder()\n    b.input('a', 16)\n    b.input('c', 16)\n"
     "    b.op('p', Op.ADD, 'a', 'q')\n    b.op('q', Op.ADD, 'c', 'p')\n"
     "    b.output('y', Op.NEG, 'p', bits=16)\n    b.output('z', Op.NEG, 'q', bits=16)\n"
     "    return b.build(['y', 'z'])\n", "cycle without a register"),
])
def test_loader_refuses_malformed_modules(tmp_path: Path, body: str, message: str) -> None:
    ref = _module(tmp_path, body)
    with pytest.raises(UserError, match=re.escape(message)) as e:
        load_config(None, controller=ref)
    assert str(e.value).startswith(f"controller '{ref}': ") and "\n" not in str(e.value)


def test_a_module_imports_its_sibling_files(tmp_path: Path) -> None:
    (tmp_path / "gains.py").write_text("K = 150.0\n")
    (tmp_path / "ctl.py").write_text(EXAMPLE.read_text().replace(
        "K = 150.0", "from gains import K"))
    g = load_config(None, controller=str(tmp_path / "ctl.py")).params
    assert {n.name: n.value for n in build_graph(g).consts}["gain_k"] == 150.0


def test_c_refuses_a_register_named_after_a_keyword(tmp_path: Path) -> None:
    from fxp_bilateral.controllers import controller_info
    from fxp_bilateral.pipeline import Pipeline
    from fxp_bilateral.targets.writer import render_target

    f = tmp_path / "kw.py"
    f.write_text(EXAMPLE.read_text().replace('"err_prev"', '"int"'))
    ref = f"{f}:build"
    with pytest.raises(UserError, match="C target: node 'int'"):  # when the graph loads
        load_config(None, controller=ref)
    cfg = load_config(None, controller=str(EXAMPLE))  # and the target's own check
    pipe = Pipeline(cfg, graph=controller_info(ref).build(cfg.params))
    with pytest.raises(UserError, match="C target: node 'int'"):
        render_target(pipe.netlist, pipe.target_options, "c")


def test_loader_refuses_unknown_names_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="not a built-in .smc, 4ch, smc_fc. nor a Python file"):
        load_config(None, controller="lqr")
    with pytest.raises(UserError, match="not found; check the path"):
        load_config(None, controller=str(tmp_path / "none.py"))


# --------------------------------------------------------------------------------------------
# The practical 4-channel controller (paper eqs. 16–21)
# --------------------------------------------------------------------------------------------
def params_with(**controller: object) -> Params:
    p = Params()
    return dataclasses.replace(p, controller=dataclasses.replace(p.controller, **controller))


def test_four_channel_default_gains() -> None:
    """eq. 21 with the sliding-mode controller's targets: Kp = m·k_p/2 = 0.035·12000/2,
    Kv = m·k_v/2, C^f = m/(2·M_c) − 1 (hand-computed)."""
    g = build_graph(params_with(name="4ch"))
    value = {n.name: n.value for n in g.consts}
    assert value["Kp_m"] == pytest.approx(210.0) and value["Kp_s"] == pytest.approx(210.0)
    assert value["Kv_m"] == pytest.approx(3.5) and value["Kv_s"] == pytest.approx(3.5)
    assert value["Cf_m"] == pytest.approx(-0.5) and value["Cb_m"] == pytest.approx(0.5)
    # a lighter slave model keeps eq. 21: C̄_m/C̄_s = Kp_m/Kp_s = m_m/m_s
    p = dataclasses.replace(params_with(name="4ch", m_s_nom=0.0175))
    v = {n.name: n.value for n in build_graph(p).consts}
    assert v["Kp_m"] / v["Kp_s"] == pytest.approx(2.0)
    assert v["Cb_m"] / v["Cb_s"] == pytest.approx(2.0)


def four_channel_poly(p: Params) -> np.ndarray:
    """Differential mode of the 4-channel controller with the observers and the velocity
    filter in the loop (derived in docs/reference.md): m·s²·(1 − Q·(1 − F))·y_d =
    −2·(Kp + Kv·s·F)·y_d, Q = g/(s+g), F = ω/(s+ω); times (s+g)(s+ω) and /m with eq. 21's
    gains: s⁴ + ω·s³ + (g·ω + k_p + k_v·ω)·s² + (k_p·(g+ω) + g·k_v·ω)·s + g·k_p·ω."""
    c = p.controller
    w, g, kp, kv = c.omega_v, c.g, c.k_p, c.k_v
    return np.array([1.0, w, g * w + kp + kv * w, kp * (g + w) + g * kv * w, g * kp * w])


@pytest.mark.parametrize("g_obs", [400.0, 150.0])
def test_four_channel_differential_mode_in_simulation(g_obs: float) -> None:
    """A light hand tap, the free response of y_d fitted (Prony, as for the sliding-mode
    controller in test_physics): the pair of the analytic polynomial. With g ≠ D the two
    controllers differ, and the sliding-mode controller's response does not fit it."""
    from fxp_bilateral.engines.sim import FloatController, Run
    from fxp_bilateral.params import Scenario, Sensors

    tap = ((0.01, None), (0.003, 2e-3), (0.003, 0.0), (0.3, None))
    light = Scenario(name="light-tap", trajectory=tap, K_h=20.0, B_h=0.0)
    fitted = {}
    for name in ("4ch", "smc"):
        p = dataclasses.replace(params_with(name=name, g=g_obs),
                                sensors=Sensors(adc_bits=24, dac_bits=24, adc_range=0.005))
        r = sim([Run(p, light, FloatController(build_graph(p)))])[0]
        assert r.phys is not None
        y_d = r.phys[:, X_M] - r.phys[:, X_S]
        ts = p.controller.Ts
        k0, k1, dec = round(0.03 / ts), round(0.2 / ts), 25
        fitted[name] = prony(y_d[k0:k1:dec], dec * ts, order=8)
    pair = pick(np.roots(four_channel_poly(params_with(g=g_obs))), 300.0)
    got = pick(fitted["4ch"], pair.imag)
    # sampling and the filters' discretization shift the decay by a few %, as for the SMC
    assert got.real == pytest.approx(pair.real, rel=0.06)
    assert got.imag == pytest.approx(pair.imag, rel=0.01)
    other = pick(fitted["smc"], pair.imag)
    assert abs(other - pair) > 10 * abs(got - pair)


def test_four_channel_equals_the_sliding_mode_polynomial_when_g_equals_D() -> None:
    """With g = D the 4-channel differential polynomial is SPEC's sliding-mode one."""
    c = Params().controller
    assert c.g == c.D
    np.testing.assert_allclose(four_channel_poly(Params()), [1, 250, 124500, 1.85e7, 7.5e8])


# --------------------------------------------------------------------------------------------
# The whole flow, bit-exact on every target, for the 4-channel controller and a user's own
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["4ch", f"{EXAMPLE}:build"], ids=["4ch", "user-pd"])
def flow_run(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
             ) -> tuple[str, Path, str]:
    from click.testing import CliRunner

    from fxp_bilateral.cli.main import cli

    out = tmp_path_factory.mktemp("flow") / "build"
    r = CliRunner().invoke(cli, ["flow", "--controller", request.param, "--verify", "--out",
                                 str(out)])
    assert r.exit_code == 0, r.output
    return request.param, out, r.output


def test_flow_verify_is_bit_exact_on_every_target(flow_run: tuple[str, Path, str]) -> None:
    import json

    ref, out, _ = flow_run
    res = json.loads((out / "verify.json").read_text())
    assert res["passed"] is True
    tools = {(r["target"], r["tool"]) for r in res["results"]}
    assert {("c", "gcc"), ("hls", "g++"), ("verilog", "verilator"), ("verilog", "icarus"),
            ("vhdl", "ghdl")} <= tools
    assert all(r["passed"] for r in res["results"])
    # the verilator run covers every step of every set, integer by integer in its testbench
    ver = [r for r in res["results"] if r["tool"] == "verilator"]
    meta = json.loads((out / "vectors" / "meta.json").read_text())
    assert all(r["steps"] == r["set_steps"] for r in ver) and len(ver) == len(meta["sets"])
    g = load_config(None, controller=ref)
    graph = build_graph(g.params)
    assert meta["columns"] == [*(n.name for n in graph.inputs), *graph.outputs, "flags"]
    assert (out / "hw_report.json").is_file()
    header = (out / "generated" / "c" / "fxpb_controller.h").read_text()
    assert f"Controller: {graph.title}." in header
    verdict = json.loads((out / "verdict.json").read_text())
    assert verdict["ok"] is True and verdict["failures"] == []


def test_a_corrupted_user_vector_fails_the_generated_testbench(
        flow_run: tuple[str, Path, str], tmp_path: Path) -> None:
    """The generated C testbench passes the set and fails on it with one DAC code changed."""
    import json
    import shutil
    import subprocess

    ref, out, _ = flow_run
    first_output = json.loads((out / "vectors" / "meta.json").read_text())["columns"][2]
    src = tmp_path / "c"
    shutil.copytree(out / "generated" / "c", src)
    exe = tmp_path / "tb"
    subprocess.run(["gcc", "-std=c99", "-O1", "-o", str(exe), str(src / "fxpb_controller.c"),
                    str(src / "fxpb_tb.c")], check=True)
    lines = (out / "vectors" / "free.txt").read_text().splitlines()
    f = lines[500].split()
    f[2] = str(int(f[2]) + 1)  # the first output code
    lines[500] = " ".join(f)
    bad = tmp_path / "free.txt"
    bad.write_text("\n".join(lines) + "\n")
    good = subprocess.run([str(exe), str(out / "vectors" / "free.txt")], capture_output=True,
                          text=True)
    assert good.returncode == 0, good.stdout
    r = subprocess.run([str(exe), str(bad)], capture_output=True, text=True)
    assert r.returncode == 1
    assert f"step 500 (line 501): {first_output}" in r.stdout


def test_compare_cli(tmp_path: Path) -> None:
    import json

    from click.testing import CliRunner

    from fxp_bilateral.cli.main import cli

    png = tmp_path / "cmp.png"
    r = CliRunner().invoke(cli, ["compare", "--json", "--plot", str(png)])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)["controllers"]
    assert list(data) == ["smc", "4ch"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = (ROOT / "docs" / "reference.md").read_text()
    for key in ["controllers", *data["smc"]]:  # every key of the JSON is defined
        assert f"`{key}`" in doc, key
    for c in data.values():
        assert set(c["scenarios"]) == {"free", "soft", "hard"}
        assert c["dsp48e"] > 0 and c["data_wl"][0] >= 1
    # with g = D the two differential modes have the same poles (the polynomials above):
    # their closed loops agree to within a few per cent on every tracking figure
    for sc in ("soft", "hard"):
        a, b = data["smc"]["scenarios"][sc], data["4ch"]["scenarios"][sc]
        assert b["pos_err_rms_um"] == pytest.approx(a["pos_err_rms_um"], rel=0.02)
        assert b["peak_fe_N"] == pytest.approx(a["peak_fe_N"], rel=0.01)
    # and with D decoupled from g they differ: the larger D tracks position tighter
    cfg = tmp_path / "d.toml"
    cfg.write_text("[controller]\nD = 1000.0\n")
    r = CliRunner().invoke(cli, ["compare", "--json", "--config", str(cfg), "--scenario",
                                 "soft"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)["controllers"]
    assert d["smc"]["scenarios"]["soft"]["pos_err_rms_um"] < \
        0.5 * d["4ch"]["scenarios"]["soft"]["pos_err_rms_um"]
