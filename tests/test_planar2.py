"""The planar2 arm: its dynamics against the textbook two-link arm, conservation laws, the
hand and the wall through the Jacobian, the coupled closed loop, and the analysis."""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fxp_bilateral.analysis.arm import jacobian, mass_matrix
from fxp_bilateral.config import parse_config
from fxp_bilateral.engines import physics
from fxp_bilateral.engines.sim import Run, axis_runs, open_loop, plant_row, simulate
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import config_from_dict
from fxp_bilateral.params import Arm, Params, Scenario
from fxp_bilateral.pipeline import Pipeline

ARM = Arm()


def _doc() -> dict:
    """A short planar2 device (its scenarios replace the built-in ones of the same names):
    a free diagonal stroke, and pushes into a soft and a hard wall along x."""
    sc = {"free": {"trajectory": [[0.01, "hold"], [0.06, [0.01, 0.005]], [0.03, "hold"]]},
          "soft": {"x_w": [0.004, "none"], "K_e": 3000.0, "B_e": 2.0,
                   "trajectory": [[0.01, "hold"], [0.06, [0.008, 0.003]], [0.04, "hold"]]},
          "hard": {"x_w": [0.003, "none"], "K_e": 20000.0, "B_e": 10.0,
                   "trajectory": [[0.01, "hold"], [0.05, [0.005, -0.002]], [0.03, "hold"]]}}
    return {"axes": {"plant": "planar2"}, "scenarios": sc}


def _pipe() -> Pipeline:
    return Pipeline(config_from_dict(_doc(), "arm.toml"))


def _params() -> Params:
    return parse_config(_doc(), "arm.toml").params


def _plant(params: Params, sc: Scenario, K_h: float = 0.0, B_h: float = 0.0,
           target: tuple[float, float] = (0.0, 0.0)) -> physics.Plant:
    """A device's two plant rows with a fixed hand target (offset from the home point)."""
    P = np.stack([plant_row(params.axis(k), replace(sc.axis(k), K_h=K_h or 1.0), ARM)
                  for k in range(2)])
    P[:, physics.Pl.K_H] = K_h
    P[:, physics.Pl.B_H] = B_h
    SEG = np.array([[[0.0, 1.0, target[0], target[0]]], [[0.0, 1.0, target[1], target[1]]]])
    return physics.Plant(P, SEG, np.array([1, 1]), np.zeros((2, 1, 2)), np.array([0, 0]))


def _textbook_M(q2: float, mot: tuple[float, float]) -> np.ndarray:
    """M(q) of two uniform links (Spong, Robot Modeling and Control, §7.4.2), I = m·l²/12
    about each link's centre, the motors' rotors on their joints."""
    l1, l2, m1, m2 = ARM.l1, ARM.l2, ARM.m1, ARM.m2
    lc1, lc2, I1, I2 = l1 / 2, l2 / 2, m1 * l1**2 / 12, m2 * l2**2 / 12
    c2 = math.cos(q2)
    M11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2 + mot[0] * l1**2
    M12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    M22 = m2 * lc2**2 + I2 + mot[1] * l2**2
    return np.array([[M11, M12], [M12, M22]])


@pytest.mark.parametrize("q2", [0.3, 1.0, math.pi / 2, 2.5])
def test_mass_matrix_is_the_textbook_arms(q2: float) -> None:
    p = _params()
    got = mass_matrix(p, ARM, q2, (0.035, 0.02))
    np.testing.assert_allclose(got, _textbook_M(q2, (0.035, 0.02)), rtol=1e-13)


def test_jacobian_is_the_derivative_of_the_end_effector() -> None:
    P = _plant(_params(), _params().scenarios[0]).P
    q = (0.4, 1.3)
    h = 1e-7
    num = np.zeros((2, 2))
    for j in range(2):
        dq = np.array(q)
        dq[j] += h
        a = np.array(physics._arm_kin(P, 0, *dq)[:2])
        dq[j] -= 2 * h
        b = np.array(physics._arm_kin(P, 0, *dq)[:2])
        num[:, j] = (a - b) / (2 * h)
    np.testing.assert_allclose(jacobian(_params(), ARM, q), num, atol=1e-8)
    x, y = physics._arm_kin(P, 0, *q)[:2]
    assert (x, y) == pytest.approx((ARM.l1 * math.cos(q[0]) + ARM.l2 * math.cos(sum(q)),
                                    ARM.l1 * math.sin(q[0]) + ARM.l2 * math.sin(sum(q))),
                                   abs=1e-15)


def _state(W0: np.ndarray, W1: np.ndarray, xi: int, vi: int) -> tuple[np.ndarray, np.ndarray]:
    q = np.array([ARM.q1 + W0[xi] / ARM.l1, ARM.q2 + W1[xi] / ARM.l2])
    return q, np.array([W0[vi] / ARM.l1, W1[vi] / ARM.l2])


def test_free_arm_keeps_its_energy_and_angular_momentum() -> None:
    """No torque, no hand, no wall: T = ½ q̇ᵀM q̇ and the base's angular momentum
    M_11·q̇1 + M_12·q̇2 (q1 is cyclic) stay constant while the arm swings through its
    coupled motion (RK4: to 1e-9 over 0.2 s)."""
    p = _params()
    plant = _plant(p, p.scenarios[0])
    W0, W1 = np.zeros(physics.N_WORK), np.zeros(physics.N_WORK)
    W0[physics.Wk.VM], W1[physics.Wk.VM] = 0.05, -0.12  # m/s at the link tips
    mot = (p.plant.m_m, p.plant.m_m)

    def invariants() -> tuple[float, float]:
        q, dq = _state(W0, W1, physics.Wk.XM, physics.Wk.VM)
        M = _textbook_M(q[1], mot)
        return 0.5 * dq @ M @ dq, (M @ dq)[0]

    T0, L0 = invariants()
    q_start = _state(W0, W1, physics.Wk.XM, physics.Wk.VM)[0]
    for k in range(10_000):
        physics._arm_period(plant, W0, W1, 0, k, 2)
    T1, L1 = invariants()
    moved = np.abs(_state(W0, W1, physics.Wk.XM, physics.Wk.VM)[0] - q_start).max()
    assert moved > 0.05
    assert abs(T1 - T0) < 1e-9 * T0 and abs(L1 - L0) < 1e-9 * abs(L0)


def test_hand_pulls_the_free_master_to_its_target() -> None:
    """No motor torque: the hand's spring-damper at the end effector (Jᵀ·F) brings the
    master's end effector to the hand's target point."""
    p = _params()
    target = (0.006, -0.004)
    plant = _plant(p, p.scenarios[0], K_h=300.0, B_h=4.0, target=target)
    W0, W1 = np.zeros(physics.N_WORK), np.zeros(physics.N_WORK)
    for k in range(100_000):  # 2 s
        physics._arm_period(plant, W0, W1, 0, k, 2)
    q, dq = _state(W0, W1, physics.Wk.XM, physics.Wk.VM)
    x0 = ARM.l1 * math.cos(ARM.q1) + ARM.l2 * math.cos(ARM.q1 + ARM.q2)
    y0 = ARM.l1 * math.sin(ARM.q1) + ARM.l2 * math.sin(ARM.q1 + ARM.q2)
    x = ARM.l1 * math.cos(q[0]) + ARM.l2 * math.cos(q[0] + q[1])
    y = ARM.l1 * math.sin(q[0]) + ARM.l2 * math.sin(q[0] + q[1])
    assert (x - x0, y - y0) == pytest.approx(target, abs=1e-7)
    assert np.abs(dq).max() < 1e-5


def test_slave_pressed_into_a_corner_balances_its_torque() -> None:
    """A constant slave torque pushing the end effector into a corner of two walls (x and
    y, both damped): at rest the walls' force F_e satisfies Jᵀ·F_e = τ, and the engine's
    joint forces f_e = τ_k/l_k are those torques."""
    p = _params()
    plant = _plant(p, p.scenario("soft"))
    P = plant.P
    P[0, physics.Pl.X_W], P[1, physics.Pl.X_W] = 0.002, 0.001
    P[:, physics.Pl.K_E], P[:, physics.Pl.B_E], P[:, physics.Pl.HAS_WALL] = 3000.0, 2.0, 1.0
    J = jacobian(p, ARM, (ARM.q1, ARM.q2))
    tau = J.T @ np.array([2.0, 1.0])  # into the corner, at the home pose
    W0, W1 = np.zeros(physics.N_WORK), np.zeros(physics.N_WORK)
    W0[physics.Wk.FAS], W1[physics.Wk.FAS] = tau[0] / ARM.l1, tau[1] / ARM.l2
    for k in range(100_000):
        physics._arm_period(plant, W0, W1, 0, k, 2)
    fh0, fe0, fh1, fe1, touch, *_ = physics._arm_sense(plant, W0, W1, 0, 0)
    assert touch
    assert abs(W0[physics.Wk.VS]) < 1e-7 and abs(W1[physics.Wk.VS]) < 1e-7
    np.testing.assert_allclose([fe0 * ARM.l1, fe1 * ARM.l2], tau, rtol=1e-6)
    q, _ = _state(W0, W1, physics.Wk.XS, physics.Wk.VS)
    F = np.linalg.solve(jacobian(p, ARM, (q[0], q[1])).T, tau)
    x0, y0 = physics._arm_kin(P, 0, ARM.q1, ARM.q2)[:2]
    x, y = physics._arm_kin(P, 0, q[0], q[1])[:2]
    assert F == pytest.approx([3000.0 * (x - x0 - 0.002), 3000.0 * (y - y0 - 0.001)], rel=1e-6)


def test_a_shoulder_torque_alone_moves_the_elbow() -> None:
    """The inertial coupling: from rest, a torque on the shoulder alone accelerates both
    joints by M⁻¹·τ (the textbook M at the home pose; the elbow's share is −M_12/det·τ_1)."""
    p = _params()
    plant = _plant(p, p.scenarios[0])
    W0, W1 = np.zeros(physics.N_WORK), np.zeros(physics.N_WORK)
    W0[physics.Wk.FAM] = 0.5  # N at the shoulder's link tip: τ1 = 0.06 N·m
    physics._arm_period(plant, W0, W1, 0, 0, 2)
    _, dq = _state(W0, W1, physics.Wk.XM, physics.Wk.VM)
    acc = np.linalg.solve(_textbook_M(ARM.q2, (p.plant.m_m, p.plant.m_m)),
                          [0.5 * ARM.l1, 0.0])
    assert acc[1] < 0 < acc[0]
    np.testing.assert_allclose(dq / p.controller.Ts, acc, rtol=1e-4)


def test_joints_of_a_device_step_together() -> None:
    """The coupled closed loop: each joint's DAC codes are the controller's on its own
    recorded ADC codes (integer by integer); a device's runs must come as adjacent joint
    pairs."""
    pipe = _pipe()
    p = pipe.cfg.params
    sc = p.scenario("free")
    runs = axis_runs(p, sc, pipe.design)
    assert [r.arm for r in runs] == [ARM, ARM]
    res = simulate(runs)
    for r in res:
        dac, *_ = open_loop(pipe.design, [r.codes])
        assert np.array_equal(dac[0], r.dac)
    with pytest.raises(ValueError, match="adjacent"):
        simulate([runs[1], runs[0]])
    with pytest.raises(ValueError, match="adjacent"):
        simulate([Run(runs[0].params, sc, pipe.design, 0, ARM)])


def test_config_refuses_what_the_arm_cannot_be() -> None:
    with pytest.raises(UserError, match=r"\[axes\].n = 3 is out of range"):
        parse_config({"axes": {"plant": "planar2", "n": 3}}, "a.toml")
    with pytest.raises(UserError, match="singularity"):
        parse_config({"axes": {"plant": "planar2"}, "arm": {"q2": 0.0}}, "a.toml")
    with pytest.raises(UserError, match=r"\[arm\] is the arm of"):
        parse_config({"arm": {"l1": 0.1}}, "a.toml")
    with pytest.raises(UserError, match="f_coulomb"):
        parse_config({"axes": {"plant": "planar2"}, "plant": {"f_coulomb": 0.01}}, "a.toml")
    with pytest.raises(UserError, match=r"\[arm\].m1 = -1"):
        parse_config({"axes": {"plant": "planar2"}, "arm": {"m1": -1}}, "a.toml")


def _same_device(monkeypatch: pytest.MonkeyPatch, runs: list[Run], *kinds: str) -> None:
    """Both joints' ADC and DAC codes, metrics and overflow counts agree on every engine."""
    res = []
    for kind in kinds:
        monkeypatch.setenv("FXPB_KERNEL", kind)
        res.append(simulate(runs))
    for a, b in zip(*res, strict=True):
        assert a.codes is not None and b.codes is not None
        assert np.array_equal(a.codes, b.codes) and np.array_equal(a.dac, b.dac)
        assert a.stats == b.stats
        assert np.array_equal(a.overflow_counts, b.overflow_counts)


@pytest.mark.parametrize("kind", ["graph", "design"])
def test_a_device_is_the_same_on_the_compiled_kernels(kind: str,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The arm's loops as the kernel modules copy them equal the table interpreter's, for the
    bit-accurate controller and the float reference."""
    pipe = _pipe()
    p = pipe.cfg.params
    sc = p.scenario("soft")
    _same_device(monkeypatch, axis_runs(p, sc, pipe.design), "table", kind)
    _same_device(monkeypatch, axis_runs(p, sc, pipe.float_model), "table", kind)


def test_a_wide_design_device_runs_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    """A design whose intermediates exceed 64 bits: the arm's loops on the Python-integer
    path (plain Python) equal the compiled double-word kernel's."""
    from .test_kernel import _wide_design

    p = _params()
    d = _wide_design("smc")
    # table: the table module's loops on vm.pure()'s steps; graph: a generated kernel
    # module run as plain Python (kernel.pure_source); design: the compiled double-word
    # kernel
    _same_device(monkeypatch, axis_runs(p, p.scenario("soft"), d), "table", "graph")
    _same_device(monkeypatch, axis_runs(p, p.scenario("soft"), d), "table", "design")


def test_the_comparison_loop_steps_the_arm_like_the_closed_loop() -> None:
    """simulate_vs_float on a device (the exploration's loop): the same metrics as the
    fixed closed loop, and its closed-loop position difference is the largest |ADC code
    difference| against the float closed loop (integers)."""
    from fxp_bilateral.engines.sim import simulate_vs_float

    pipe = _pipe()
    p = pipe.cfg.params
    sc = p.scenario("soft")
    fl = simulate(axis_runs(p, sc, pipe.float_model))
    fx = simulate(axis_runs(p, sc, pipe.design))
    ref = {r.key: r.codes for r in fl}
    cmp = simulate_vs_float(axis_runs(p, sc, pipe.design), pipe.float_model, ref)  # type: ignore[arg-type]
    for c, f, r in zip(cmp, fx, fl, strict=True):
        assert c.stats == f.stats and c.axis == f.axis
        assert f.codes is not None and r.codes is not None
        assert c.pos_diff_max_lsb == int(np.abs(f.codes.astype(np.int64) - r.codes).max())


def test_flow_verifies_the_arm_bit_exact_on_every_target(tmp_path: Path) -> None:
    """The main job on a short planar2 device with --verify: every target bit-exact on the
    coupled loop's vectors (each period two lines, the joints' codes of the arm simulated
    together, integer by integer those of the fixed closed loop), the arm's figure, the
    analysis per joint at each scenario's pose, and the verdict."""
    import json
    import subprocess

    from fxp_bilateral.config import config_to_toml

    from .test_bad_input import exe

    path = tmp_path / "arm.toml"
    path.write_text(config_to_toml(config_from_dict(_doc(), "arm.toml")))
    out = tmp_path / "out"
    r = subprocess.run([exe(), "flow", "--config", str(path), "--out", str(out), "--verify"],
                       capture_output=True, text=True, timeout=1800,
                       env={**os.environ, "FXPB_NO_HW": "1"})  # CI time: no Yosys here
    assert r.returncode == 0, r.stdout + r.stderr
    table = (out / "summary.txt").read_text()
    for target, tool in (("c", "gcc"), ("hls", "g++"), ("verilog", "verilator"),
                         ("verilog", "icarus"), ("vhdl", "ghdl")):
        assert any(ln.split()[:2] == [target, tool] and " bit-exact" in ln
                   for ln in table.splitlines()), (target, tool, table)
    assert (out / "arm.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "hw_report.json").exists()
    an = json.loads((out / "analysis.json").read_text())
    assert [len(a["arm_poses"]) for a in an["axes"]] == [3, 3]
    assert an["axes"][0]["arm_poses"][1]["K_e"] > 0 and an["axes"][0]["cases"]["soft"]["contact"]
    pipe = _pipe()
    lines = (out / "vectors" / "soft.txt").read_text().splitlines()
    for r_ in (x for x in pipe.fixed_runs() if x.name == "soft"):
        assert r_.codes is not None and r_.dac is not None
        got = np.array([[int(v) for v in ln.split()[:4]] for ln in lines[r_.axis::2]])
        assert np.array_equal(got[:, :2], r_.codes) and np.array_equal(got[:, 2:], r_.dac)


def test_the_example_device_is_the_readmes() -> None:
    """docs/examples/planar2.toml loads: the arm of the README, walls along x only."""
    from fxp_bilateral.load import load_config

    ex = Path(__file__).resolve().parents[1] / "docs" / "examples" / "planar2.toml"
    p = load_config(str(ex)).params
    assert (p.axes.n, p.axes.plant, p.axes.arm) == (2, "planar2", ARM)
    assert [s.axis(1).x_w for s in p.scenarios] == [None, None, None]
    assert [s.axis(0).x_w for s in p.scenarios] == [None, 0.005, 0.005]


def test_a_device_stops_early_as_one() -> None:
    """The exploration's early stop: once either joint exceeds a limit the device stops
    (both joints' figures cover the same steps, a multiple of 64, fewer than the run's)."""
    from fxp_bilateral.engines.sim import simulate_vs_float

    pipe = _pipe()
    p = pipe.cfg.params
    sc = p.scenario("soft")
    fl = simulate(axis_runs(p, sc, pipe.float_model))
    ref = {r.key: r.codes for r in fl}
    cmp = simulate_vs_float(axis_runs(p, sc, pipe.design), pipe.float_model, ref,  # type: ignore[arg-type]
                            limits=(-1.0, 1e9, 1e9))
    assert [c.stopped for c in cmp] == [True, True]
    assert cmp[0].steps_run == cmp[1].steps_run == 64
