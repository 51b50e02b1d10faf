"""``fxp-bilateral analyze`` against independent facts.

The expectations come from outside the code under test: SPEC §2's characteristic polynomial of
the differential mode (a closed form of the parameters), the project's own closed-loop engine
(RK4 plant, the float and the bit-accurate controller), the independent discrete model of
tests/test_physics.py (SPEC §2 written by hand in numpy), the paper's eq. 22 with
Z_c = 2·M_c·s from eq. 36, and hand-made code sequences for the limit-cycle detector. Each
check is also shown failing on a model it must reject.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral.analysis.limit_cycle import exact_period, mean_period, measure
from fxp_bilateral.analysis.linear import ControllerSS, constant_values, controller_ss
from fxp_bilateral.analysis.plant import OUTPUTS, closed_loop, simulate_linear
from fxp_bilateral.analysis.report import analyze
from fxp_bilateral.analysis.stability import Spectrum
from fxp_bilateral.analysis.stiffness import B_E_GRID, stiffness_map
from fxp_bilateral.analysis.twoport import two_port, wall_impedance
from fxp_bilateral.cli.main import cli
from fxp_bilateral.config import Config
from fxp_bilateral.engines.sim import PHYS_FIELDS, Run, RunResult, simulate
from fxp_bilateral.errors import UserError
from fxp_bilateral.load import config_from_dict
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Op
from fxp_bilateral.params import Scenario, Sensors
from fxp_bilateral.pipeline import Pipeline

from .test_physics import closed_loop_matrix, diff_mode_poly

PIPE = Pipeline()
P0 = PIPE.cfg.params
TS = P0.controller.Ts


def pipeline_with(**controller: float) -> Pipeline:
    """The default config with some [controller] values changed."""
    cfg = PIPE.cfg
    p = dataclasses.replace(cfg.params,
                            controller=dataclasses.replace(cfg.params.controller, **controller))
    return Pipeline(dataclasses.replace(cfg, params=p))


def exact_model(pipe: Pipeline, sensing: str = "observer") -> ControllerSS:
    return controller_ss(pipe.graph, constant_values(pipe.graph, None), sensing)


def s_poles(A: np.ndarray) -> np.ndarray:
    return np.log(np.linalg.eigvals(A).astype(complex)) / TS


def matches_polynomial(pipe: Pipeline, coeffs: np.ndarray) -> bool:
    """Every root of ``coeffs`` has a closed-loop pole (no hand, no wall) within 3 % of it
    (the sampling shifts the continuous roots by ~1 %, SPEC §2)."""
    s = s_poles(closed_loop(pipe.cfg.params, exact_model(pipe), 0.0, 0.0).A)
    return all(np.min(np.abs(s - r)) <= 0.03 * abs(r) for r in np.roots(coeffs))


@pytest.fixture(scope="module")
def report() -> dict[str, object]:
    """One ``analyze --json`` of the default config through the command line."""
    r = CliRunner().invoke(cli, ["analyze", "--json"])
    assert r.exit_code == 0, r.output
    data: dict[str, object] = json.loads(r.output)
    return data


# --------------------------------------------------------------------------------------------
# 1. The linear model from the graph: SPEC §2's polynomial and the independent model
# --------------------------------------------------------------------------------------------
def test_characteristic_polynomial_of_spec() -> None:
    coeffs = diff_mode_poly(P0)
    np.testing.assert_allclose(coeffs, [1, 250, 124500, 1.85e7, 7.5e8], rtol=1e-12)
    assert matches_polynomial(PIPE, coeffs)
    # the lightly damped pair −38.7 ± 320j is among the graph model's poles, to ~1 %
    s = s_poles(closed_loop(P0, exact_model(PIPE), 0.0, 0.0).A)
    pair = s[np.argmin(np.abs(s - complex(-38.7, 320.0)))]
    assert pair.real == pytest.approx(-38.7, rel=0.03)
    assert pair.imag == pytest.approx(320.0, rel=0.003)
    # the check rejects a different controller, and accepts it against its own polynomial
    other = pipeline_with(k_p=20000.0, D=400.0)
    assert not matches_polynomial(other, coeffs)
    assert matches_polynomial(other, diff_mode_poly(other.cfg.params))


@pytest.mark.parametrize("delay", [0, 1])
def test_graph_model_equals_the_independent_model(delay: int) -> None:
    """Same eigenvalues as tests/test_physics.py's hand-written SPEC §2 model, every case."""
    ctrl = exact_model(PIPE)
    for sc in PIPE.scenarios:
        K_e, B_e = (sc.K_e, sc.B_e) if sc.x_w is not None else (0.0, 0.0)
        ours = np.linalg.eigvals(closed_loop(P0, ctrl, sc.K_h, sc.B_h, K_e, B_e, delay).A)
        ref = np.linalg.eigvals(closed_loop_matrix(P0, sc.K_h, sc.B_h, K_e, B_e, delay))
        # with delay our model holds the force in flight twice (f_prev and the DAC queue):
        # the extra eigenvalues are 0
        ours = ours[np.abs(ours) > 1e-9] if delay else ours
        ref = ref[np.abs(ref) > 1e-9] if delay else ref
        assert len(ours) == len(ref)
        for z in ref:
            assert np.min(np.abs(ours - z)) < 1e-8, (sc.name, z)
        # the check fails on another loop (the hand twice as stiff)
        other = np.linalg.eigvals(closed_loop_matrix(P0, 2 * sc.K_h, sc.B_h, K_e, B_e, delay))
        assert max(np.min(np.abs(ours - z)) for z in other) > 1e-6


def test_spectral_radius_per_scenario(report: dict[str, object]) -> None:
    cases = report["cases"]
    assert isinstance(cases, dict) and set(cases) == {s.name for s in PIPE.scenarios}
    # SPEC §2: the sampled closed loop's largest eigenvalue magnitude is ≈ 0.9995
    assert cases["free"]["spectral_radius"] == pytest.approx(0.9995, abs=1e-4)
    for name, c in cases.items():
        lam = np.array([complex(re, im) for re, im in c["eigenvalues"]])
        assert c["spectral_radius"] == pytest.approx(float(np.abs(lam).max()), rel=1e-9)
        assert c["stable"] and c["spectral_radius"] < 1.0, name
        # quantizing the constants moves the radius by < 1e-6 in the default design
        assert abs(c["spectral_radius"] - c["spectral_radius_exact"]) < 1e-6
        assert c["least_damped"]["damping"] <= c["slowest"]["damping"] + 1e-12


# --------------------------------------------------------------------------------------------
# 2. The linear model reproduces the engine's small-signal closed loop, step by step
# --------------------------------------------------------------------------------------------
def preload_run(pipe: Pipeline, model: object) -> tuple[RunResult, np.ndarray, Scenario]:
    """The engine from rest with the slave pressed by a wall 1 mm behind it (a constant
    force K_e·1 mm from t = 0; the loop stays in contact, i.e. linear)."""
    sc = Scenario("preload", trajectory=((0.1, None),), x_w=-1e-3, K_e=300.0, B_e=1.0)
    (r,) = simulate([Run(pipe.cfg.params, sc, model)])  # type: ignore[arg-type]
    assert r.phys is not None
    assert r.phys[:, PHYS_FIELDS.index("f_e")].min() > 0.1  # never left the wall
    F = np.zeros((r.steps, 2))
    F[:, 1] = -sc.K_e * (sc.x_w or 0.0)  # the wall's preload, held
    return r, F, sc


def linear_error(r: RunResult, Y: np.ndarray) -> dict[str, float]:
    """Largest difference engine − linear model, relative to the signal's peak."""
    assert r.phys is not None
    out = {}
    for i, name in enumerate(PHYS_FIELDS):
        y = Y[:, OUTPUTS.index(name)]
        out[name] = float(np.abs(r.phys[:, i] - y).max() / np.abs(y).max())
    return out


@pytest.mark.parametrize("delay", [0, 1])
def test_linear_model_reproduces_the_engine(delay: int) -> None:
    """Float controller, 24-bit ADC/DAC (quantization ~1e-6 of the signal): every step of
    x_m, x_s, f_h, f_e, v_m, v_s agrees to 1e-6 of its peak, and the DAC codes to 1e-5."""
    cfg = PIPE.cfg
    p = dataclasses.replace(cfg.params, sensors=Sensors(adc_bits=24, dac_bits=24,
                                                        adc_range=0.005),
                            controller=dataclasses.replace(cfg.params.controller,
                                                           delay_steps=delay))
    pipe = Pipeline(dataclasses.replace(cfg, params=p))
    r, F, sc = preload_run(pipe, pipe.float_model)
    ctrl = exact_model(pipe)
    Y = simulate_linear(closed_loop(p, ctrl, sc.K_h, sc.B_h, sc.K_e, sc.B_e), F)
    err = linear_error(r, Y)
    assert max(err.values()) < 1e-6, err
    assert r.dac is not None
    dac = Y[:, [OUTPUTS.index("dac_code_m"), OUTPUTS.index("dac_code_s")]]
    assert np.abs(r.dac - dac).max() < 1e-5 * np.abs(dac).max()
    # the check fails on a model with the other delay
    wrong = simulate_linear(closed_loop(p, ctrl, sc.K_h, sc.B_h, sc.K_e, sc.B_e, 1 - delay), F)
    assert max(linear_error(r, wrong).values()) > 1e-3


def test_linear_model_reproduces_the_fixed_point_design() -> None:
    """The default design (16-bit ADC/DAC, every node rounded) against the linear model with
    its quantized constants: positions within one ADC code of the model at every step."""
    r, F, sc = preload_run(PIPE, PIPE.design)
    ctrl = controller_ss(PIPE.graph, constant_values(PIPE.graph, PIPE.design))
    Y = simulate_linear(closed_loop(P0, ctrl, sc.K_h, sc.B_h, sc.K_e, sc.B_e), F)
    assert r.codes is not None
    codes = Y[:, [OUTPUTS.index("x_m"), OUTPUTS.index("x_s")]] / P0.LSB_x
    assert np.abs(r.codes - codes).max() <= 1.0
    assert max(linear_error(r, Y)[k] for k in ("x_m", "x_s", "f_e")) < 1e-3
    # and fails on a model of another loop (the wall 10 % stiffer)
    wrong = simulate_linear(closed_loop(P0, ctrl, sc.K_h, sc.B_h, 1.1 * sc.K_e, sc.B_e), F)
    assert np.abs(r.codes - wrong[:, [0, 2]] / P0.LSB_x).max() > 10.0


# --------------------------------------------------------------------------------------------
# 3. The stiffness map, and a wall it calls unstable going unstable in the engine
# --------------------------------------------------------------------------------------------
def test_stiffness_map_keys(report: dict[str, object]) -> None:
    smap = report["stiffness_map"]
    assert isinstance(smap, list)
    keys = {(m["B_e"], m["delay_steps"], m["sensing"]) for m in smap}
    assert keys == {(b, d, s) for b in B_E_GRID for d in (0, 1) for s in ("observer", "ideal")}
    assert {0.0, 1.0, 10.0, 20.0} <= {m["B_e"] for m in smap}
    by = {(m["B_e"], m["delay_steps"], m["sensing"]): m["K_e_max"] for m in smap}
    for (b, d, s), k in by.items():
        assert k is None or 0 <= k < 1e9
        if d == 1 and k is not None and by[(b, 0, s)] is not None:
            assert k <= by[(b, 0, s)] * (1 + 1e-6)  # a delay never helps here
    # the scenarios' walls are inside the map (the physics tests run them stable)
    for sc in PIPE.scenarios:
        if sc.x_w is not None:
            near = min(B_E_GRID, key=lambda b: abs(b - sc.B_e))
            k = by[(near, 0, "observer")]
            assert k is None or sc.K_e < k


def wall_oscillation(r: RunResult) -> tuple[float, int, float]:
    """(std of f_e over the last 0.2 s, steps out of contact in it, envelope growth rate
    [1/s] between 0.05 s and 0.1 s: log of the f_e std ratio of two 25 ms windows)."""
    assert r.phys is not None
    f_e = r.phys[:, PHYS_FIELDS.index("f_e")]
    tail = f_e[-round(0.2 / TS):]
    n = round(0.025 / TS)
    a = f_e[round(0.05 / TS): round(0.05 / TS) + n].std()
    b = f_e[round(0.1 / TS): round(0.1 / TS) + n].std()
    return float(tail.std()), int(np.count_nonzero(tail == 0.0)), float(np.log(b / a) / 0.05)


def test_a_wall_the_map_calls_unstable_goes_unstable_in_the_engine() -> None:
    """A fast observer (g = ω_v = 2500 rad/s) on an undamped wall: the map's edge K*; the
    engine (float controller, RK4 plant, 16-bit ADC/DAC) pressed into the wall by the hand
    stays in contact at 0.7·K* and oscillates out of contact at 1.5·K*, growing at the rate
    of the linear model's unstable pole."""
    pipe = pipeline_with(g=2500.0, omega_v=2500.0)
    p = pipe.cfg.params
    ctrl = exact_model(pipe)
    (edge,) = stiffness_map(p, {"observer": ctrl}, 300.0, 4.0, B_e=(0.0,), delays=(0,))
    assert edge.K_e_max is not None
    K = edge.K_e_max
    runs = [Run(p, Scenario(f"wall-{f}", trajectory=((0.05, 2e-3), (0.45, None)), x_w=0.0,
                            K_e=f * K, B_e=0.0), pipe.float_model) for f in (0.7, 1.5)]
    stable, unstable = simulate(runs)
    sigma = float(np.log(Spectrum.of(closed_loop(p, ctrl, 300.0, 4.0, 1.5 * K, 0.0).A,
                                     TS).radius) / TS)
    assert sigma > 10.0  # the linear model: an e-fold in < 0.1 s
    std_s, lost_s, _ = wall_oscillation(stable)
    std_u, lost_u, growth = wall_oscillation(unstable)
    assert lost_s == 0 and std_s < 0.05  # quantization noise only (f_e ≈ 0.6 N)
    assert lost_u > 1000 and std_u > 0.3  # bouncing off the wall
    assert growth == pytest.approx(sigma, rel=0.3)


def test_default_edge_at_zero_damping_is_marginal() -> None:
    """Default gains: an undamped wall is unstable beyond the map's edge, but only just
    (the loop adds ~1e-6 per period of damping to the wall's lossless mode)."""
    ctrl = controller_ss(PIPE.graph, constant_values(PIPE.graph, PIPE.design))
    (edge,) = stiffness_map(P0, {"observer": ctrl}, 300.0, 4.0, B_e=(0.0,), delays=(0,))
    assert edge.K_e_max is not None
    r = [Spectrum.of(closed_loop(P0, ctrl, 300.0, 4.0, f * edge.K_e_max, 0.0).A, TS).radius
         for f in (0.9, 1.1, 3.0)]
    assert r[0] < 1.0 < r[1] < r[2] < 1.0 + 1e-5


# --------------------------------------------------------------------------------------------
# 4. Transparency: Z_t → Z_c + Z_e at low frequency (paper eq. 22), eq. 14 against the loop
# --------------------------------------------------------------------------------------------
def eq22_error(pipe: Pipeline, M_c: float, omega: np.ndarray, B_e: float) -> float:
    """max |Z_t − (Z_c + Z_e)| / |Z_c| on a viscous environment Z_e = B_e, Z_c = 2·M_c·jω
    (eq. 36: M_c·ÿ_c = f_h − f_e with y_c = x_m + x_s)."""
    tp = two_port(pipe.cfg.params, exact_model(pipe), omega)
    Z_c = 2.0 * M_c * 1j * omega
    return float(np.max(np.abs(tp.Z_t(0.0, B_e) - (Z_c + B_e)) / np.abs(Z_c)))


def test_transmitted_impedance_eq22() -> None:
    omega = 2 * np.pi * np.array([0.1, 0.2, 0.5])
    M_c = P0.controller.M_c
    for B_e in (0.0, 1.0, 3.0):
        assert eq22_error(PIPE, M_c, omega, B_e) < 0.02
    # the ideal's hybrid matrix at low frequency, eq. 23: h12 = 1, h21 = −1, h22 = 0
    tp = two_port(P0, exact_model(PIPE), omega)
    np.testing.assert_allclose(tp.h12, 1.0, atol=1e-3)
    np.testing.assert_allclose(tp.h21, -1.0, atol=1e-3)
    assert np.abs(tp.h22).max() < 1e-3
    # a controller with twice the virtual mass: its own Z_c passes, the default's fails
    heavy = pipeline_with(M_c=2 * M_c)
    assert eq22_error(heavy, 2 * M_c, omega, 1.0) < 0.03
    assert eq22_error(heavy, M_c, omega, 1.0) > 0.5
    # and leaving Z_c out fails too (Z_t − Z_e is the teleoperator's own impedance)
    tp1 = two_port(P0, exact_model(PIPE), omega)
    assert np.max(np.abs(tp1.Z_t(0.0, 1.0) - 1.0) / np.abs(2 * M_c * 1j * omega)) > 0.9


def test_spring_walls_are_transmitted_at_low_frequency() -> None:
    """For the soft and hard walls Z_t/Z_e → 1 as ω → 0, the error falling like ω (the
    position loop's integral stiffness in series with the wall)."""
    omega = 2 * np.pi * np.array([1e-3, 1e-2, 1e-1])
    tp = two_port(P0, exact_model(PIPE), omega)
    for sc in PIPE.scenarios:
        if sc.x_w is None:
            continue
        err = np.abs(tp.Z_t(sc.K_e, sc.B_e) / wall_impedance(omega, sc.K_e, sc.B_e) - 1)
        assert err[0] < 0.01, sc.name
        assert 5 < err[1] / err[0] < 20, sc.name  # ∝ ω


def test_eq14_equals_the_loop_with_the_wall_inside() -> None:
    """Z_t from h (eq. 14) against f_h/v_m of the sampled loop with the wall in the plant."""
    from fxp_bilateral.analysis.twoport import driving_point_impedance

    omega = 2 * np.pi * np.logspace(-1, 2, 13)
    for sensing in ("observer", "ideal"):
        ctrl = exact_model(PIPE, sensing)
        tp = two_port(P0, ctrl, omega)
        for K_e, B_e in ((300.0, 1.0), (2e4, 10.0)):
            direct = driving_point_impedance(P0, ctrl, omega, K_e, B_e)
            assert np.abs(tp.Z_t(K_e, B_e) / direct - 1).max() < 0.01


def test_llewellyn_figures(report: dict[str, object]) -> None:
    tr = report["transparency"]
    assert isinstance(tr, dict) and set(tr) == {"observer", "ideal"}
    for t in tr.values():
        # η of the transparency-optimized teleoperator is ≡ 1 (eq. 15 with eq. 13), so a
        # real one sits around 1; the flag must agree with the minima it reports
        assert t["llewellyn"] == (t["eta_min"] >= 1.0 and t["re_h11_min"] >= 0.0)
        assert t["h11_over_Zc_at_1hz"] == pytest.approx(1.0, abs=0.01)
        assert set(t["walls"]) == {"soft", "hard"}
    # a passive ideal two-port (a pure mass: h = [[Ms, 1], [−1, 0]], eq. 23) gives η = 1
    from fxp_bilateral.analysis.twoport import TwoPort

    w = np.array([1.0, 10.0])
    mass = TwoPort(w, 0.07j * w, np.ones(2, complex), -np.ones(2, complex), np.zeros(2, complex))
    np.testing.assert_allclose(mass.eta, 1.0)
    lossy = TwoPort(w, 0.07j * w + 1.0, np.ones(2, complex), -np.ones(2, complex),
                    0.1 * np.ones(2, complex))
    np.testing.assert_allclose(lossy.eta, 1.2)  # 1 + 2·1·0.1


# --------------------------------------------------------------------------------------------
# 5. Limit cycles: the detector on known sequences, then the engine at rest
# --------------------------------------------------------------------------------------------
def fake_run(codes: np.ndarray, dac: np.ndarray) -> RunResult:
    sc = Scenario("rest-free", trajectory=((len(codes) * TS, None),))
    return RunResult(Run(P0, sc, PIPE.float_model), len(codes), {},
                     codes=codes.astype(np.int32), dac=dac.astype(np.int32))


def test_limit_cycle_detector_on_known_sequences() -> None:
    n = round(1.0 / TS)
    k = np.arange(n)
    still = np.zeros((n, 2))
    # settled at the equilibrium (3 LSB)
    r = measure(fake_run(still + 3, still), "x", (3.0, 3.0))
    assert r.verdict == "settles" and r.amplitude_adc_lsb == (0.0, 0.0)
    # stuck 4 LSB away: a dead band
    r = measure(fake_run(still + 7, still + 20), "x", (3.0, 3.0))
    assert r.verdict == "dead band" and r.rest_error_adc_lsb == pytest.approx(4.0)
    # a square wave of period 50 between codes 2 and 4 on the slave, DAC ±9
    sq = np.where(k % 50 < 25, 1, -1)
    codes = np.column_stack([np.full(n, 3), 3 + sq])
    dac = np.column_stack([9 * sq, -9 * sq])
    r = measure(fake_run(codes, dac), "x", (3.0, 3.0))
    assert r.verdict == "limit cycle" and r.period_exact and r.period_steps == 50
    assert r.amplitude_adc_lsb == (0.0, 1.0) and r.amplitude_dac_lsb == (9.0, 9.0)
    assert r.adc_changes_per_s == pytest.approx(2 * n / 50, rel=0.01)
    # not exactly periodic (a jittered period ~ 37): the mean period
    rs = np.random.default_rng(3)
    edges = np.cumsum(rs.integers(15, 23, size=n // 15))
    y = (np.searchsorted(edges, k) % 2).astype(int)
    assert exact_period(np.column_stack([y, y])) is None
    r = measure(fake_run(np.column_stack([y, y]), np.column_stack([y, -y])), "x", (0.5, 0.5))
    assert r.verdict == "limit cycle" and not r.period_exact
    assert r.period_steps == pytest.approx(38.0, rel=0.1)
    assert mean_period(np.zeros(10)) is None


def test_rest_runs(report: dict[str, object]) -> None:
    rest = report["limit_cycles"]
    assert isinstance(rest, list)
    assert report["narrow_design"] == "wl22"
    names = {s.name for s in PIPE.scenarios}
    assert {(r["design"], r["case"]) for r in rest} == {
        (d, c) for d in ("float", "design", "wl22") for c in names}
    for r in rest:
        assert r["verdict"] in ("settles", "dead band", "limit cycle")
        assert r["overflow_count"] == 0
        # at rest the quantized loops stay within a few LSB of the equilibrium
        assert max(r["amplitude_adc_lsb"]) <= 3 and abs(r["rest_error_adc_lsb"]) <= 3
        if r["verdict"] == "limit cycle":
            assert r["period_steps"] is not None and r["period_steps"] >= 2


# --------------------------------------------------------------------------------------------
# 6. Generic graphs: any linear graph has a model, a non-linear one is refused
# --------------------------------------------------------------------------------------------
def test_any_linear_graph() -> None:
    """y[k] = y[k−1] + c·u[k] (an integrator): A = 1, B = c, C = c_out·1, D = c_out·c."""
    b = GraphBuilder()
    b.input("u", 16)
    b.const("c", 0.5)
    b.const("k", 3.0)
    b.delay("y_prev", "y")
    b.op("cu", Op.MUL, "c", "u")
    b.op("y", Op.ADD, "y_prev", "cu")
    b.output("out", Op.MUL, "y", "k", bits=16)
    ss = controller_ss(b.build(("out",)), {"c": 0.5, "k": 3.0})
    assert ss.states == ("y_prev",)
    np.testing.assert_allclose([ss.A[0, 0], ss.B[0, 0], ss.C[0, 0], ss.D[0, 0]],
                               [1.0, 0.5, 3.0, 1.5])
    # it has a model, but no place in the two-motor teleoperator loop
    with pytest.raises(UserError, match="2 ADC inputs"):
        closed_loop(P0, ss, 300.0, 4.0)


def test_a_product_of_two_signals_is_refused() -> None:
    b = GraphBuilder()
    b.input("u", 16)
    b.delay("y_prev", "y")
    b.output("y", Op.MUL, "u", "y_prev", bits=16)
    with pytest.raises(UserError, match="node y: product of u and y_prev"):
        controller_ss(b.build(("y",)), {})
    # ideal sensing needs the estimates declared
    with pytest.raises(UserError, match="estimate"):
        controller_ss(b.build(("y",)), {}, "ideal")


def test_other_controllers_through_the_same_graph() -> None:
    """The paper's 4-channel architecture, when the config knows it: same path, stable."""
    try:
        cfg: Config = config_from_dict({"controller": {"name": "4ch"}})
    except UserError:
        pytest.skip("no 4-channel controller in this build")
    a = analyze(Pipeline(cfg), limit_cycles=False)
    for c in a.cases:
        assert c.spectrum.stable, c.scenario.name


def test_exact_flag_and_delay() -> None:
    """--exact: the constants' exact values; the config's delay goes into the cases."""
    a = analyze(pipeline_with(delay_steps=1), exact=True, limit_cycles=False)
    d = a.to_json()
    assert d["constants"] == "exact" and d["design_hash"] is None and d["delay_steps"] == 1
    assert len(d["cases"]["free"]["eigenvalues"]) == 4 + a.ctrl.n + 2  # + forces in flight
    assert math.isclose(d["cases"]["free"]["spectral_radius"],
                        d["cases"]["free"]["spectral_radius_exact"])


def test_port_velocities_make_a_bare_mass_lossless() -> None:
    """A controller that applies no force leaves two free masses: with the mean velocity over
    the period as port velocity, h11 = (2·m_m/Ts)·j·tan(ωTs/2) exactly (no loss, no gain)."""
    b = GraphBuilder()
    b.input("code_m", 16)
    b.input("code_s", 16)
    b.const("zero", 1.0)  # set to 0 in the linear model below (a graph refuses a zero)
    b.output("dac_m", Op.MUL, "zero", "code_m", bits=16)
    b.output("dac_s", Op.MUL, "zero", "code_s", bits=16)
    ctrl = controller_ss(b.build(("dac_m", "dac_s")), {"zero": 0.0})
    omega = 2 * np.pi * np.logspace(-1, 4, 11)
    tp = two_port(P0, ctrl, omega)
    expected = 2 * P0.plant.m_m / TS * 1j * np.tan(omega * TS / 2)
    np.testing.assert_allclose(tp.h11, expected, rtol=1e-9)
    np.testing.assert_allclose(tp.h12, 0.0, atol=1e-12)  # no coupling without a controller


def test_reference_doc_defines_every_key(report: dict[str, object]) -> None:
    """docs/reference.md names every key ``analyze --json`` writes (scenario names, wall
    names and the quoted frequencies aside)."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "reference.md").read_text()
    names = {s.name for s in PIPE.scenarios} | {"1", "10", "100"}
    found: set[str] = set()

    def walk(v: object) -> None:
        if isinstance(v, dict):
            for k, x in v.items():
                if k not in names:
                    found.add(k)
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)

    walk(report)
    missing = sorted(k for k in found if f"`{k}`" not in doc and f".{k}`" not in doc
                     and f"`{k}." not in doc and f".{k}," not in doc and f" {k}," not in doc)
    assert not missing, missing
    assert "SPEC" not in doc


def test_a_nonlinear_node_the_linearization_does_not_know_is_refused() -> None:
    """No fall-through: an op without a linearization (here a sum, which the linear path
    takes before) is an error, not taken as a table read."""
    import numpy as np

    from fxp_bilateral.analysis.linear import _linearized
    from fxp_bilateral.model.builder import GraphBuilder
    from fxp_bilateral.model.graph import Op

    b = GraphBuilder()
    b.input("u", 16)
    b.input("w", 16)
    b.output("y", Op.ADD, "u", "w", bits=16)
    b.output("z", Op.SUB, "u", "w", bits=16)
    g = b.build(["y", "z"])
    one = np.ones(1)
    with pytest.raises(AssertionError, match="no linearization of"):
        _linearized(g, g["y"], {"u": one, "w": one}, {"u": 0.0, "w": 0.0, "y": 0.0}, one)
