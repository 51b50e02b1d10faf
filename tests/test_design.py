"""Fixed-point designs: the [types] table, constants, widths, DSP48E, the default design."""

from __future__ import annotations

import tomllib
from fractions import Fraction
from pathlib import Path

import pytest

from fxp_bilateral.api import fixed_report
from fxp_bilateral.config import Config
from fxp_bilateral.controllers import build_graph
from fxp_bilateral.errors import UserError
from fxp_bilateral.fixedpoint.design import iwl_for, resolve_design
from fxp_bilateral.fixedpoint.fxtype import FxType, Overflow, Round
from fxp_bilateral.fixedpoint.tables import DEFAULT_TYPES_FILE, default_rules_table
from fxp_bilateral.load import config_from_dict, load_config
from fxp_bilateral.netlist.dsp import dsp48e_count, dsp48e_total, products
from fxp_bilateral.netlist.lowering import lower
from fxp_bilateral.params import Params
from fxp_bilateral.pipeline import Pipeline, design_for
from fxp_bilateral.stages.design_report import design_report
from fxp_bilateral.stages.ranges import propose

ROOT = Path(__file__).resolve().parents[1]
GRAPH = build_graph(Params())
RANGES = {n.name: (-0.75, 0.5) for n in GRAPH}


def resolve(table: dict) -> object:
    """A design and its netlist (lowering refuses intermediates wider than 128 bits)."""
    d = resolve_design(GRAPH, table, "t.toml", float_ranges=lambda: RANGES)
    lower(d)
    return d


def test_iwl_for_counts_the_sign_bit() -> None:
    assert iwl_for(0.75) == 1  # <±WL,1> holds [-1, 1)
    assert iwl_for(1.0) == 2
    assert iwl_for(0.01) == -5  # 2^-7 = 0.0078 < 0.01 < 2^-6
    assert iwl_for(3.0, signed=False) == 2


def test_types_precedence_node_group_default() -> None:
    d = resolve({"default": {"wl": 20, "round": "truncate"},
                 "groups": {"observer": {"wl": 30, "overflow": "wrap"}},
                 "nodes": {"z_m": "<±40,5>", "u_c": {"type": "<±12,-2>", "round": "half-up"}}})
    assert d.type_of("x_m").fx == FxType(True, 20, iwl_for(0.75) + 1)
    assert d.type_of("x_m").rnd is Round.TRUNCATE
    assert d.type_of("p_m").fx.wl == 30 and d.type_of("p_m").ovf is Overflow.WRAP
    assert d.type_of("z_m").fx == FxType(True, 40, 5)
    assert d.type_of("z_m").ovf is Overflow.WRAP  # group modes still apply to the node
    assert d.type_of("u_c").fx == FxType(True, 12, -2) and d.type_of("u_c").rnd is Round.HALF_UP
    assert d.type_of("z_m_prev").fx == d.type_of("z_m").fx  # registers hold their source type
    assert d.type_of("dac_m").fx == FxType(True, 16, 16)  # I/O format is fixed


@pytest.mark.parametrize("table, msg", [
    ({"nodes": {"nope": "<±8,2>"}}, "unknown node 'nope'"),
    ({"nodes": {"v_m_prev": "<±8,2>"}}, "register"),
    ({"groups": {"nope": "<±8,2>"}}, "unknown group 'nope'"),
    ({"default": {"wl": 65}}, "1..64"),
    ({"default": {"round": "nearest"}}, "round"),
    ({"default": {"overflow": "clip"}}, "overflow"),
    ({"default": {"colour": 1}}, "unknown key 'colour'"),
    ({"nodes": {"x_m": "<±8,200>"}}, "x_m"),
    ({"nodes": {"x_m": {"type": "<±8,2>", "wl": 9}}}, "both"),
    ({"nodes": {"dac_m": "<±18,18>"}}, "fixed type"),
    ({"nodes": {"k_p": "<±18,4>"}}, "cannot be represented"),
    ({"nodes": {"Ts": "<±8,2>"}}, "quantizes to 0"),
    ({"nodes": {"r_m": "<±64,-60>", "v_m": "<±64,60>"}}, "128"),
])
def test_bad_types_are_one_line_user_errors(table: dict, msg: str) -> None:
    with pytest.raises(UserError, match=msg) as e:
        resolve(table)
    assert "\n" not in str(e.value)


def test_constants_quantized_half_even_with_reported_errors() -> None:
    d = design_for(load_config(None))
    for n in GRAPH.consts:
        t = d.fx(n.name)
        scaled = Fraction(n.value) / t.lsb
        # independent: nearest integer, ties to even (Python's round on a Fraction)
        assert d.const_raw[n.name] == round(scaled)
        err, rel = d.const_error(n.name)
        assert abs(err) <= float(t.lsb) / 2
        assert t.wl == 18  # every constant fits the DSP48E's 18-bit port
    assert d.const_error("k_p") == (0.0, 0.0)


def test_dsp48e_mapping() -> None:
    assert dsp48e_count(25, 18) == 1
    assert dsp48e_count(18, 25) == 1
    assert dsp48e_count(26, 18) == 2
    assert dsp48e_count(32, 18) == 2
    assert dsp48e_count(32, 32) == 4  # SPEC §8: all-32-bit products need 4 each


def test_default_design_meets_its_criteria() -> None:
    """SPEC §5/§8: the committed default tracks float within 2 ADC LSB closed loop, 8 DAC LSB
    open loop, never overflows and fits the LX30 (32 DSP48E)."""
    cfg = load_config(None)
    d = design_for(cfg)
    rep = fixed_report(Pipeline(cfg)).to_json()["scenarios"]
    assert set(rep) == {"free", "soft", "hard"}
    for name, m in rep.items():
        assert m["overflow_count"] == 0, name
        assert m["pos_diff_max_lsb"] <= 2, name
        assert m["fm_diff_max_lsb"] <= 8 and m["fs_diff_max_lsb"] <= 8, name
        assert m["saturated_steps"] == 0, name
    assert dsp48e_total(lower(d)) <= 32
    assert lower(d).fits_int64
    for p in products(lower(d)):
        assert min(p.wa, p.wb) <= 18


def test_default_design_file_is_what_ranges_derives_from_its_seed() -> None:
    """Drift check: the committed default equals `ranges` run on the default design rules,
    and a config without [types] (the rules, IWLs from its ranges) gives the same design."""
    seed = Config(types=default_rules_table())
    p = propose(Pipeline(seed), 1)
    assert p.overflows == 0 and p.widened == {}
    derived = p.types_table(dict(seed.types))
    committed = tomllib.loads(DEFAULT_TYPES_FILE.read_text())["types"]
    assert derived == committed, (
        "default design is stale: run fxp-bilateral ranges --config "
        "fxp_bilateral/data/default_design_seed.toml --out fxp_bilateral/data/"
        "default_design.toml --force")
    assert design_for(seed).hash == design_for(load_config(None)).hash


def test_config_without_types_derives_its_design_from_its_own_ranges(tmp_path: Path) -> None:
    """Other sensors: the committed constant types (made for a 16-bit ADC) would not hold the
    new LSB_x; the rules give a design that fits and runs without overflow."""
    f = tmp_path / "c.toml"
    f.write_text("[sensors]\nadc_bits = 14\ndac_bits = 12\n")
    cfg = load_config(f)
    d = design_for(cfg)
    assert d.fx("code_m") == FxType(True, 14, 14) and d.fx("dac_m") == FxType(True, 12, 12)
    assert d.const_raw["LSB_x"] > 0
    rep = fixed_report(Pipeline(cfg)).to_json()["scenarios"]
    assert all(m["overflow_count"] == 0 and m["pos_diff_max_lsb"] <= 2 for m in rep.values())


def test_too_narrow_design_reports_overflows() -> None:
    cfg = config_from_dict({"types": {"nodes": {"u_d": "<±25,5>", "Ds_d": "<±25,5>"}}},
                           "narrow.toml")
    cfg = Config(params=cfg.params, types={**load_config(None).types, **{
        "nodes": {**load_config(None).types["nodes"], "u_d": "<±25,5>", "Ds_d": "<±25,5>"}}},
        source="narrow.toml")
    rep = design_report(Pipeline(cfg))
    assert rep["overflow_count"] > 0
    assert set(rep["overflow_by_node"]) >= {"u_d"}
    row = next(n for n in rep["nodes"] if n["name"] == "u_d")
    assert row["margin_bits"] < 0 and row["overflow_count"] > 0
