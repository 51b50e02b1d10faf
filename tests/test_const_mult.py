"""Products by a constant as shift-adds (``[hardware] const_mult``): the canonical signed-digit
form against an exhaustive search, the choice ``auto`` makes on the paper's design (derived by
hand from its constants), the config's refusal, the netlist's DSP48E estimate against Yosys,
and every HDL target bit-exact with shift-adds — parallel and shared, on a graph of constants
chosen for their corner cases — each testbench shown failing on a corrupted vector."""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fxp_bilateral.config import Config
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import load_config
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, Op
from fxp_bilateral.netlist.csd import signed_digits
from fxp_bilateral.netlist.dsp import dsp48e_total, products, shift_adds
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline
from fxp_bilateral.stages.design_report import design_of, format_design
from fxp_bilateral.targets.hdl import HdlPlan
from fxp_bilateral.targets.hw_report import find_yosys, hw_report
from fxp_bilateral.targets.registry import target
from fxp_bilateral.targets.verify import required_tools, run_set, write_target

from .conftest import IN_CI, need_tool
from .helpers import check_every_testbench, open_loop_set, stress_codes


# --- the signed digits ---------------------------------------------------------------------------
@cache
def fewest_digits(k: int) -> int:
    """The fewest non-zero digits of any signed-digit form of k, by trying both digits at
    every odd step (an exhaustive search, independent of the non-adjacent-form rule); a
    negative k has the digits of −k negated."""
    if k < 0:
        return fewest_digits(-k)
    if k <= 1:
        return k
    if k % 2 == 0:
        return fewest_digits(k // 2)
    return 1 + min(fewest_digits((k - 1) // 2), fewest_digits((k + 1) // 2))


def check_digits(k: int) -> None:
    ds = signed_digits(k)
    assert sum(d.sign << d.shift for d in ds) == k
    assert all(d.sign in (1, -1) for d in ds)
    shifts = [d.shift for d in ds]
    gaps = [b - a for a, b in zip(shifts, shifts[1:], strict=False)]
    assert all(g >= 2 for g in gaps)  # ascending, no two non-zero digits side by side
    assert len(ds) == fewest_digits(k)


def test_signed_digits_every_small_constant() -> None:
    for k in range(-4096, 4097):
        check_digits(k)
    assert signed_digits(0) == ()
    assert [(d.sign, d.shift) for d in signed_digits(25)] == [(1, 0), (-1, 3), (1, 5)]
    assert [(d.sign, d.shift) for d in signed_digits(-(2**17))] == [(-1, 17)]


@given(st.integers(-(2**70), 2**70))
def test_signed_digits_wide_constants(k: int) -> None:
    check_digits(k)


# --- the choice ----------------------------------------------------------------------------------
def with_hw(params: Params, **kw: Any) -> Params:
    return dataclasses.replace(params, hardware=dataclasses.replace(params.hardware, **kw))


def paper(**hw: Any) -> Pipeline:
    """The built-in default (the paper's design) with ``[hardware]`` keys changed."""
    cfg = load_config(None)
    return Pipeline(dataclasses.replace(cfg, params=with_hw(cfg.params, **hw)))


def test_auto_on_the_paper_design_takes_the_few_digit_constants() -> None:
    """By hand: g/m = 8.75 = 35·2⁻² (35 = 2⁵ + 2² − 1), k_v = 200 = 25·2³ (25 = 2⁵ − 2³ + 1),
    D = 250 = 125·2 (125 = 2⁷ − 2² + 1) have 3 signed digits, k_p = 12000 = 375·2⁵
    (375 = 2⁹ − 2⁷ − 2³ − 1) has 4: two adder levels at most, and each of their products
    takes a DSP48E (p_m and p_s two: v is 32 bits). Every other constant has 5 to 9 digits."""
    nl = paper().netlist
    auto = shift_adds(nl, "auto")
    assert set(auto) == {"p_m", "p_s", "kv_dy_d", "kp_y_d", "Ds_c", "Ds_d"}
    assert {n: len(s.digits) for n, s in auto.items()} == {
        "p_m": 3, "p_s": 3, "kv_dy_d": 3, "kp_y_d": 4, "Ds_c": 3, "Ds_d": 3}
    assert shift_adds(nl, "dsp") == {}
    csd = shift_adds(nl, "csd")
    assert set(csd) == {p.node for p in products(nl) if p.const_operand}
    full, saved = dsp48e_total(nl), sum(p.dsp48e for p in products(nl) if p.node in auto)
    assert saved == 8 and dsp48e_total(nl, "auto") == full - 8
    assert dsp48e_total(nl, "csd") == 0  # every product of the paper's law has a constant


def test_design_report_names_each_products_implementation() -> None:
    pipe = paper(const_mult="auto")
    rep = design_of(pipe, with_fixed=False)
    rows = {r.node: r for r in rep.products}
    assert rows["kp_y_d"].impl == "shift-add" and rows["kp_y_d"].csd_digits == 4
    assert rows["kp_y_d"].dsp48e == 0 and rows["x_m"].impl == "dsp48e"
    assert rows["x_m"].csd_digits == 9 and rep.to_json()["const_mult"] == "auto"
    assert rep.dsp48e_total == rep.hdl_dsp48e == 17
    text = format_design(rep)
    assert "CSD digits" in text and "const_mult = auto: 6 product(s)" in text


def test_latency_is_not_lengthened_by_shift_adds() -> None:
    """A shift-add is issued in its product's stage (module doc of netlist.csd): the parallel
    datapath keeps its latency; on one shared multiplier the products that leave it no longer
    wait for it (csd: none is left, the parallel latency)."""
    lat = {(dsp, m): HdlPlan(p.netlist, p.target_options).latency for dsp in (0, 1)
           for m in ("dsp", "auto", "csd") for p in [paper(dsp=dsp, const_mult=m)]}
    assert lat[0, "dsp"] == lat[0, "auto"] == lat[0, "csd"] == 26
    assert lat[1, "csd"] == 26 <= lat[1, "auto"] <= lat[1, "dsp"] == 28


def test_config_refuses_an_unknown_const_mult(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text('[hardware]\nconst_mult = "fast"\n')
    with pytest.raises(UserError) as e:
        load_config(f)
    msg = str(e.value)
    assert "\n" not in msg and "[hardware].const_mult" in msg and '"auto"' in msg
    f.write_text('[hardware]\nconst_mult = "csd"\n')
    assert load_config(f).params.hardware.const_mult == "csd"


# --- a graph of constants at their corners ------------------------------------------------------
def const_graph() -> Graph:
    """Products by constants of 1, 2, 3, 4 and many signed digits, negative ones, the most
    negative constant word, the constant on either side, an unsigned operand, a registered
    operand, and a product of two variables that stays on a multiplier."""
    b = GraphBuilder()
    b.input("in_a", 16)
    b.input("in_b", 16)
    for name, v in (("k_pow", 0.125), ("k_two", 0.75), ("k_three", -6.25), ("k_four", 11.71875),
                    ("k_many", 0.7071067811865476), ("k_neg1", -1.0), ("k_min", -2.0)):
        b.const(name, v)
    b.op("m_pow", Op.MUL, "in_a", "k_pow")
    b.op("m_two", Op.MUL, "k_two", "in_b")  # the constant first
    b.op("m_three", Op.MUL, "in_a", "k_three")
    b.op("mag", Op.ABS, "in_b")  # unsigned
    b.op("m_four", Op.MUL, "mag", "k_four")
    b.op("ab", Op.ADD, "in_a", "in_b")
    b.delay("ab_prev", "ab")
    b.op("m_many", Op.MUL, "ab_prev", "k_many")
    b.op("m_neg1", Op.MUL, "k_neg1", "in_b")
    b.op("m_min", Op.MUL, "in_a", "k_min")
    b.op("m_var", Op.MUL, "in_a", "in_b")
    b.op("s1", Op.ADD, "m_pow", "m_two")
    b.op("s2", Op.SUB, "m_three", "m_four")
    b.op("s3", Op.ADD, "m_many", "m_neg1")
    b.op("s4", Op.ADD, "m_min", "m_var")
    b.op("s5", Op.ADD, "s1", "s2")
    b.output("out_a", Op.ADD, "s5", "s3", bits=16)
    b.output("out_b", Op.SUB, "s4", "s2", bits=16)
    return b.build(["out_a", "out_b"], title="products by constants at their corners")


CONST_TYPES: dict[str, Any] = {
    "default": {"wl": 26, "const_wl": 18},
    "nodes": {"mag": "<+16,16>", "k_min": "<±18,2>", "m_var": {"wl": 40},
              "m_min": {"overflow": "wrap"}}}


def const_pipe(**hw: Any) -> Pipeline:
    return Pipeline(Config(params=with_hw(Params(), **hw), types=CONST_TYPES, source="t.toml"),
                    graph=const_graph())


def test_the_constant_graph_has_the_corners_it_claims() -> None:
    nl = const_pipe().netlist
    digits = {n: len(s.digits) for n, s in shift_adds(nl, "csd").items()}
    assert digits["m_pow"] == 1 and digits["m_two"] == 2 and digits["m_three"] == 3
    assert digits["m_four"] == 4 and digits["m_many"] > 4 and "m_var" not in digits
    raw = {k.name: k.raw for k in nl.consts}
    assert raw["k_min"] == -(2**17)  # the most negative word of <±18,2>
    assert nl.word("mag").signed is False
    auto = set(shift_adds(nl, "auto"))
    assert "m_many" not in auto and "m_four" in auto


@pytest.mark.parametrize("const_mult, dsp", [("csd", 0), ("csd", 1), ("auto", 0),
                                             ("auto", 2)])
def test_every_hdl_target_is_bit_exact_with_shift_adds_and_fails_a_corrupted_vector(
        const_mult: str, dsp: int, tmp_path: Path) -> None:
    for t in ("verilator", "iverilog", "vvp", "ghdl", "make", "g++"):
        need_tool(t)
    pipe = const_pipe(const_mult=const_mult, dsp=dsp)
    assert shift_adds(pipe.netlist, const_mult)
    vs = open_loop_set(pipe, "consts", stress_codes(600, seed=3))
    check_every_testbench(pipe, ["verilog", "vhdl"], vs, tmp_path, bad_out=200, bad_flag=7)


def test_shift_add_hdl_has_no_multiplier_for_them(tmp_path: Path) -> None:
    """The Verilog of ``csd`` multiplies only the two variables; ``dsp`` multiplies all."""
    for mode, n_mul in (("dsp", 8), ("csd", 1)):
        src = tmp_path / mode
        write_target(const_pipe(const_mult=mode), "verilog", src)
        text = (src / "fxpb_top.v").read_text()
        muls = [ln for ln in text.splitlines() if " * " in ln and "//" not in ln]
        assert len(muls) == n_mul, mode


# --- against Yosys ---------------------------------------------------------------------------
@pytest.mark.parametrize("design, const_mult, dsp", [("consts", "csd", 0), ("paper", "auto", 0),
                                                     ("consts", "auto", 1)])
def test_dsp48e_estimate_equals_yosys_with_shift_adds(design: str, const_mult: str,
                                                      dsp: int) -> None:
    y = find_yosys("yosys") or find_yosys()
    if y is None:
        if IN_CI:
            pytest.fail("yosys not installed (CI must install it: see .ci/run)")
        pytest.skip("yosys not installed")

    def pipe_of(mode: str) -> Pipeline:
        if design == "consts":
            return const_pipe(const_mult=mode, dsp=dsp)
        return paper(const_mult=mode, dsp=dsp)

    pipe, base = pipe_of(const_mult), pipe_of("dsp")
    rep = hw_report(pipe.netlist, pipe.target_options, y, cache=False)
    assert rep.dsp48e == rep.netlist_dsp48e
    if dsp == 0:
        assert rep.dsp48e == dsp48e_total(pipe.netlist, const_mult) < dsp48e_total(base.netlist)
    assert rep.latency_cycles <= HdlPlan(base.netlist, base.target_options).latency
    sas = shift_adds(pipe.netlist, const_mult)
    assert rep.shift_adds == len(sas) > 0
    d = rep.to_json()
    assert d["const_mult"] == const_mult
    assert d["shift_add_adders"] == sum(s.adders for s in sas.values())


def test_a_planted_wrong_digit_is_caught(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The shift-add HDL of constants one LSB off (k + 1) fails the true vectors: the test
    above would see a shift-add that is not the product."""
    import fxp_bilateral.netlist.csd as csd

    for t in ("iverilog", "vvp"):
        need_tool(t)
    pipe = const_pipe(const_mult="csd")
    vs = open_loop_set(pipe, "consts", stress_codes(300, seed=5))
    good = tmp_path / "good.txt"
    good.write_text(vs.text())
    true_digits = csd.signed_digits
    monkeypatch.setattr(csd, "signed_digits", lambda k: true_digits(k + 1))
    src = tmp_path / "verilog"
    write_target(const_pipe(const_mult="csd"), "verilog", src)
    tb = next(t for t in target("verilog").testbenches() if t.name == "icarus")
    work = tmp_path / "build"
    work.mkdir()
    r = run_set(tb.build(src, work, required_tools(["verilog"])), tb, "verilog", "consts",
                good, vs.steps, None)
    assert not r.passed and "FAIL" in r.message, r.message
