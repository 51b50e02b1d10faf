"""TOML configuration: defaults, merge rules, validation (SPEC §3, §9)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fxp_bilateral.config import config_to_toml
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import config_from_dict, load_config
from fxp_bilateral.params import Params


def test_defaults_are_the_papers_tables() -> None:
    p = load_config(None).params
    assert (p.plant.m_m, p.plant.m_s, p.plant.f_max) == (0.035, 0.035, 3.6)
    c = p.controller
    assert (c.D, c.k_p, c.k_v, c.M_c, c.g, c.omega_v, c.Ts) == (250, 12000, 200, 0.035, 250,
                                                                  250, 20e-6)
    assert p.LSB_x == pytest.approx(0.05 / 65536) and p.LSB_f == pytest.approx(7.2 / 65536)
    assert p.scenario_names == ("free", "soft", "hard")
    assert [s.steps(c.Ts) for s in p.scenarios] == [125_000, 140_000, 140_000]
    soft = p.scenario("soft")
    assert (soft.x_w, soft.K_e, soft.B_e) == (0.005, 300, 1)
    assert p.scenario("hard").K_e == 20000 and p.scenario("free").x_w is None


def test_written_default_round_trips(tmp_path: Path) -> None:
    cfg = load_config(None)
    f = tmp_path / "c.toml"
    f.write_text(config_to_toml(cfg))
    back = load_config(f)
    assert back.params == cfg.params
    assert back.types == cfg.types
    assert config_to_toml(back) == config_to_toml(cfg)


def test_merge_key_by_key_and_scenarios_added_or_replaced() -> None:
    cfg = config_from_dict({
        "controller": {"D": 300.0, "m_m_nom": 0.04},
        "scenarios": {
            "mine": {"trajectory": [[0.1, "hold"], [0.2, 0.003]], "noise_lsb": 1.5, "seed": 3},
            "soft": {"trajectory": [[0.05, 0.001]], "x_w": 0.0005, "K_e": 100.0},
        },
    })
    p = cfg.params
    assert p.controller.D == 300 and p.controller.k_p == 12000  # untouched keys keep defaults
    assert p.m_m_nom == 0.04 and p.m_s_nom == p.plant.m_s
    assert p.scenario_names == ("free", "soft", "hard", "mine")
    mine = p.scenario("mine")
    assert mine.trajectory == ((0.1, None), (0.2, 0.003)) and mine.K_h == 300
    assert p.scenario("soft").duration == pytest.approx(0.05)  # replaced as a whole
    assert p.scenario("soft").B_e == 0.0


@pytest.mark.parametrize("data, msg", [
    ({"plant": {"mass": 1.0}}, "unknown key 'mass' in \\[plant\\]"),
    ({"plnt": {}}, "unknown table \\[plnt\\]"),
    ({"plant": {"m_m": -1.0}}, "m_m .* must be > 0"),
    ({"plant": {"m_m": float("nan")}}, "not finite"),
    ({"controller": {"Ts": "fast"}}, "not a number"),
    ({"controller": {"delay_steps": 2}}, "delay_steps"),
    ({"sensors": {"adc_bits": 1}}, "adc_bits"),
    ({"scenarios": {"x": {"K_h": 1.0}}}, "has no trajectory"),
    ({"scenarios": {"x": {"trajectory": [[0.1]]}}}, "not a pair"),
    ({"scenarios": {"x": {"trajectory": [[-0.1, 0.0]]}}}, "duration"),
    ({"scenarios": {"x": {"trajectory": [[0.1, "stay"]]}}}, "target"),
    ({"scenarios": {"x": {"trajectory": [[0.1, 0.0]], "x_w": 0.001}}}, "K_e"),
    ({"scenarios": {"all": {"trajectory": [[0.1, 0.0]]}}}, "reserved"),
    ({"scenarios": {"x": {"trajectory": [[1e-7, 0.0]]}}}, "shorter than one period"),
    ({"scenarios": {"x": {"trajectory": [[0.1, 0.0]], "wall": 1}}}, "unknown key 'wall'"),
    ({"types": {"nodes": {"v_q": "<±8,2>"}}}, "unknown node 'v_q'"),
    ({"types": {"default": {"round": "up"}}}, "round"),
])
def test_invalid_configs_are_rejected_with_one_line(data: dict, msg: str) -> None:
    with pytest.raises(UserError, match=msg) as e:
        config_from_dict(data, "my.toml")
    assert str(e.value).startswith("my.toml") and "\n" not in str(e.value)


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="not found"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant\nm_m = 1")
    with pytest.raises(UserError, match="invalid TOML"):
        load_config(bad)


def test_params_dataclass_defaults_are_immutable() -> None:
    p = Params()
    with pytest.raises(AttributeError):
        p.plant.m_m = 1.0  # type: ignore[misc]
