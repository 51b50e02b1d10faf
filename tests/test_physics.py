"""Physics of the closed-loop simulation, checked against independent facts (SPEC §1–4).

Nothing here compares the simulation with numbers it printed itself: the expectations come from
the parameters through closed-form physics (characteristic polynomial, static equilibrium,
momentum and work balances), from an independent discrete-time linear model of SPEC §2 plus the
plant written below in numpy, or from the simulation's own invariances (step size, batching,
seeding). The simulation is the float reference (FloatController).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fxp_bilateral.controllers import build_graph
from fxp_bilateral.engines.sim import PHYS_FIELDS, FloatController, Run, RunResult, simulate
from fxp_bilateral.params import Controller, Params, Scenario, Sensors

P0 = Params()
TS = P0.controller.Ts
DEFAULT_NAMES = ("free", "soft", "hard")
X_M, X_S, F_H, F_E, V_M, V_S = (PHYS_FIELDS.index(n)
                                for n in ("x_m", "x_s", "f_h", "f_e", "v_m", "v_s"))


def run_of(p: Params, sc: Scenario) -> Run:
    return Run(p, sc, FloatController(build_graph(p)))


def sim(runs: list[Run], nsub: int = 2) -> list[RunResult]:
    res = simulate(runs, record=True, nsub=nsub)
    for r in res:
        assert r.phys is not None and r.codes is not None and r.dac is not None
        assert np.isfinite(r.phys).all()
    return res


@pytest.fixture(scope="module")
def defaults() -> dict[str, RunResult]:
    """The three default scenarios (SPEC §4), one batch, nsub = 2 (h = 10 µs)."""
    res = sim([run_of(P0, P0.scenario(n)) for n in DEFAULT_NAMES], nsub=2)
    return {r.name: r for r in res}


def arrays(r: RunResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    assert r.phys is not None and r.codes is not None and r.dac is not None
    return r.phys, r.codes, r.dac


# --------------------------------------------------------------------------------------------
# Independent models (written from SPEC §1–2, not from the package)
# --------------------------------------------------------------------------------------------
def diff_mode_poly(p: Params) -> np.ndarray:
    """SPEC §2: differential mode with the filtered velocity, continuous approximation."""
    c = p.controller
    w, kv, kp, D = c.omega_v, c.k_v, c.k_p, c.D
    return np.array([1.0, w, kv * w + kp + D * w, kp * w + D * kv * w + D * kp, D * kp * w])


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential: scaling and squaring of a Taylor series (numpy only)."""
    norm = float(np.abs(M).sum(axis=1).max())
    sq = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0 else 0
    A = M / 2.0**sq
    E = np.eye(len(M))
    T = np.eye(len(M))
    for k in range(1, 25):
        T = T @ A / k
        E = E + T
    for _ in range(sq):
        E = E @ E
    return E


def closed_loop_matrix(p: Params, K_h: float, B_h: float, K_e: float = 0.0, B_e: float = 0.0,
                       delay_steps: int = 0) -> np.ndarray:
    """One control period of the linearised closed loop: X[k+1] = A·X[k] (no quantization).

    State: x_m, v_m, x_s, v_s (plant at t_k), x_prev (2), v (2), z (2), i_c, i_d, f_prev (2).
    Plant: exact zero-order-hold discretisation of m·a = f + fext with the hand spring-damper
    on the master (x_hd = 0: an input, irrelevant for the eigenvalues) and the wall in contact
    (linear) on the slave. Controller: SPEC §2 steps 1–8 literally.
    """
    c = p.controller
    m_m, m_s, Ts = p.plant.m_m, p.plant.m_s, c.Ts
    A = np.zeros((4, 4))
    B = np.zeros((4, 2))
    A[0, 1] = A[2, 3] = 1.0
    A[1, 0], A[1, 1] = -K_h / m_m, -B_h / m_m
    A[3, 2], A[3, 3] = -K_e / m_s, -B_e / m_s
    B[1, 0], B[3, 1] = 1.0 / m_m, 1.0 / m_s
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4:] = A, B
    E = expm(aug * Ts)
    phi, gam = E[:4, :4], E[:4, 4:]
    alpha, beta = math.exp(-c.omega_v * Ts), math.exp(-c.g * Ts)
    gm = np.array([c.g * p.m_m_nom, c.g * p.m_s_nom])

    def step(X: np.ndarray) -> np.ndarray:
        plant, x_prev, v_prev, z_prev = X[0:4], X[4:6], X[6:8], X[8:10]
        i_c_prev, i_d_prev, f_prev = X[10], X[11], X[12:14]
        x = plant[[0, 2]]                                              # step 1
        v = alpha * v_prev + (1 - alpha) / Ts * (x - x_prev)           # step 2
        z = beta * z_prev + (1 - beta) * (f_prev + gm * v)             # step 3
        fh_hat, fe_hat = gm[0] * v[0] - z[0], -(gm[1] * v[1] - z[1])
        y_d, dy_c, dy_d = x[0] - x[1], v[0] + v[1], v[0] - v[1]        # step 4
        ueq_c = (fh_hat - fe_hat) / c.M_c                              # step 5
        ueq_d = -(c.k_v * dy_d + c.k_p * y_d)
        i_c, i_d = i_c_prev + Ts * ueq_c, i_d_prev + Ts * ueq_d        # step 6
        u_c = ueq_c + c.D * (i_c - dy_c)                               # step 7
        u_d = ueq_d + c.D * (i_d - dy_d)
        f = np.array([p.m_m_nom * (u_c + u_d) / 2, p.m_s_nom * (u_c - u_d) / 2])  # step 8
        applied = f if delay_steps == 0 else f_prev
        return np.concatenate([phi @ plant + gam @ applied, x, v, z, [i_c, i_d], f])

    return np.column_stack([step(e) for e in np.eye(14)])


def z_to_s(lam: np.ndarray, Ts: float) -> np.ndarray:
    return np.log(lam.astype(complex)) / Ts


def pick(roots: np.ndarray, omega: float) -> complex:
    """The root in the upper half plane whose imaginary part is closest to omega."""
    up = roots[roots.imag > 0]
    return complex(up[np.argmin(np.abs(up.imag - omega))])


def prony(y: np.ndarray, dt: float, order: int) -> np.ndarray:
    """Continuous poles of a free response: least-squares linear prediction (Prony)."""
    n = len(y)
    lagged = np.column_stack([y[order - i - 1: n - i - 1] for i in range(order)])
    a, *_ = np.linalg.lstsq(lagged, y[order:], rcond=None)
    return z_to_s(np.roots(np.concatenate([[1.0], -a])), dt)


# --------------------------------------------------------------------------------------------
# 1. The differential mode (SPEC §2)
# --------------------------------------------------------------------------------------------
def test_differential_mode_polynomial() -> None:
    coeffs = diff_mode_poly(P0)
    np.testing.assert_allclose(coeffs, [1, 250, 124500, 1.85e7, 7.5e8], rtol=1e-12)
    roots = np.roots(coeffs)
    assert (roots.real < 0).all()
    pair = pick(roots, 320.0)
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    # SPEC quotes the roots to one decimal (−38.7 ± 320j, −101.6, −71.0)
    assert pair.real == pytest.approx(-38.7, abs=0.05)
    assert pair.imag == pytest.approx(320.0, abs=0.5)
    np.testing.assert_allclose(real, [-101.6, -71.0], atol=0.05)
    assert -pair.real / abs(pair) == pytest.approx(0.12, abs=0.005)   # ζ
    assert pair.imag / (2 * math.pi) == pytest.approx(51.0, abs=0.5)  # Hz


def test_discrete_linear_model() -> None:
    """The sampled closed loop (independent model above): stable, |λ|max ≈ 0.9995 (SPEC §2)."""
    sc = P0.scenario("free")
    lam = np.linalg.eigvals(closed_loop_matrix(P0, sc.K_h, sc.B_h))
    # with the default hand the slowest mode is the common mode on the hand spring
    # (≈ −26 ± 61j 1/s, 10 Hz): exp(−26·Ts) = 0.99948
    assert np.abs(lam).max() == pytest.approx(0.9995, abs=1e-4)
    for name in ("soft", "hard"):   # in contact (wall linear), still stable
        w = P0.scenario(name)
        lam_c = np.linalg.eigvals(closed_loop_matrix(P0, w.K_h, w.B_h, w.K_e, w.B_e))
        assert np.abs(lam_c).max() < 0.9995
    # one period of computation delay: still stable (test 8 runs it)
    lam_d = np.linalg.eigvals(closed_loop_matrix(P0, sc.K_h, sc.B_h, delay_steps=1))
    assert np.abs(lam_d).max() < 0.9996
    # without any external impedance the modes decouple: the differential pair of the sampled
    # loop is SPEC's continuous root, shifted by the sampling (filter/ZOH delay) by ~1 %
    s_free = z_to_s(np.linalg.eigvals(closed_loop_matrix(P0, 0.0, 0.0)), TS)
    cont = pick(np.roots(diff_mode_poly(P0)), 320.0)
    disc = pick(s_free, cont.imag)
    assert disc.real == pytest.approx(cont.real, rel=0.03)
    assert disc.imag == pytest.approx(cont.imag, rel=0.003)


def test_differential_mode_in_simulation() -> None:
    """Excite y_d = x_m − x_s with a short hand tap and fit its free response (Prony).

    Why a light hand: the hand spring-damper acts on the master only, so the differential mode
    sees half of it as plant impedance: ÿ_d gets −K_h/(2m)·y_d − B_h/(2m)·ẏ_d, i.e. 4286 1/s²
    and 57 1/s with the default hand. The SMC integral rejects that only inside its bandwidth
    D = 250 rad/s, below the mode's 320 rad/s, so with the default hand the mode decays at
    ≈ 73.5 1/s (discrete model below), not SPEC's 38.7. SPEC's polynomial is the mode without
    external impedance, so the main experiment uses a light tap (K_h = 20 N/m, B_h = 0:
    K_h/(2m) = 286 1/s² is 0.2 % of the s² coefficient) and compares with SPEC; the default
    hand is compared with the independent discrete model that includes it. 24-bit ADC/DAC
    over ±5 mm make quantization negligible (the tap's y_d is a few µm, ~5 LSB of the real
    16-bit ADC, where the fit falls apart).
    """
    p = dataclasses.replace(P0, sensors=Sensors(adc_bits=24, dac_bits=24, adc_range=0.005))
    tap = ((0.01, None), (0.003, 2e-3), (0.003, 0.0), (0.3, None))  # 2 mm out and back, 6 ms
    light = Scenario(name="light-tap", trajectory=tap, K_h=20.0, B_h=0.0)
    hand = Scenario(name="default-hand-tap", trajectory=tap)  # K_h = 300, B_h = 4
    res = sim([run_of(p, light), run_of(p, hand)])

    def fitted_pole(r: RunResult, omega: float) -> complex:
        phys, _, _ = arrays(r)
        y_d = phys[:, X_M] - phys[:, X_S]
        k0, k1, dec = round(0.03 / TS), round(0.2 / TS), 25   # 14 ms after the tap, 0.5 ms grid
        assert np.abs(y_d[k0:k1]).max() > 1e-6              # ≥ 2000 LSB of this ADC
        return pick(prony(y_d[k0:k1:dec], dec * TS, order=8), omega)

    cont = pick(np.roots(diff_mode_poly(P0)), 320.0)
    # (this model's common mode on the undamped 20 N/m spring is marginal, |λ| = 1 + 2e-7,
    # i.e. growth over ~100 s: irrelevant in 0.3 s; the differential pair is what we compare)
    model_light = pick(z_to_s(np.linalg.eigvals(closed_loop_matrix(p, 20.0, 0.0)), TS), 320.0)
    s_light = fitted_pole(res[0], cont.imag)
    # simulation vs SPEC's continuous roots: the sampling shifts the decay by ~1.5 % (see the
    # discrete model), Prony's bias here is < 0.5 % → 5 % on the decay, 1 % on the frequency
    assert -s_light.real == pytest.approx(38.7, rel=0.05)
    assert s_light.imag / (2 * math.pi) == pytest.approx(cont.imag / (2 * math.pi), rel=0.01)
    assert s_light.imag / (2 * math.pi) == pytest.approx(51.0, abs=0.5)
    # and vs the independent sampled model of the same loop: much tighter
    assert s_light.real == pytest.approx(model_light.real, rel=0.01)
    assert s_light.imag == pytest.approx(model_light.imag, rel=0.003)

    model_hand = pick(z_to_s(np.linalg.eigvals(closed_loop_matrix(p, hand.K_h, hand.B_h)), TS),
                      320.0)
    s_hand = fitted_pole(res[1], model_hand.imag)
    assert s_hand.real == pytest.approx(model_hand.real, rel=0.01)
    assert s_hand.imag == pytest.approx(model_hand.imag, rel=0.003)
    assert -s_hand.real > 1.5 * 38.7   # the default hand roughly doubles the damping


# --------------------------------------------------------------------------------------------
# 2. Hold in contact: hand spring and wall in series (SPEC §4)
# --------------------------------------------------------------------------------------------
def contact_hold(sc: Scenario) -> tuple[float, float, float]:
    """(start, end, x_hd) of the hold at the deepest hand target (into the wall)."""
    t, x, best = 0.0, 0.0, (0.0, 0.0, -math.inf)
    for dur, tgt in sc.trajectory:
        if tgt is None and x > best[2]:
            best = (t, t + dur, x)
        x = x if tgt is None else tgt
        t += dur
    return best


@pytest.mark.parametrize(("name", "x_hd_spec", "x_spec", "f_spec"),
                         [("soft", 17e-3, 11.0e-3, 1.80), ("hard", 11.8e-3, 5.10e-3, 2.01)])
def test_contact_equilibrium(defaults: dict[str, RunResult], name: str, x_hd_spec: float,
                             x_spec: float, f_spec: float) -> None:
    sc = P0.scenario(name)
    assert sc.x_w is not None
    _, t1, x_hd = contact_hold(sc)
    assert x_hd == pytest.approx(x_hd_spec)
    K_h, K_e, x_w = sc.K_h, sc.K_e, sc.x_w
    x_eq = (K_h * x_hd + K_e * x_w) / (K_h + K_e)
    f_eq = K_e * (x_eq - x_w)
    assert x_eq == pytest.approx(x_spec, abs=0.005e-3)
    assert f_eq == pytest.approx(f_spec, abs=0.005)
    phys, _, _ = arrays(defaults[name])
    t = np.arange(len(phys)) * TS
    w = (t >= t1 - 0.15) & (t < t1)       # the last 0.15 s of the 0.3 s hold
    x_m, x_s, f_h, f_e = (float(phys[w, i].mean()) for i in (X_M, X_S, F_H, F_E))
    # In steady state the integrators force y_d = 0 in ADC codes and f̂_h = f̂_e, and the
    # observers' DC gain is 1, so f_h = f_e to a DAC LSB and x_m = x_s to an ADC LSB. Solving
    # K_h·(x_hd − x_m) = K_e·(x_s − x_w) with |x_m − x_s| ≤ LSB_x moves x by ≤ LSB_x and f by
    # ≤ K_h·K_e/(K_h+K_e)·LSB_x (0.11 mN soft, 0.23 mN hard). Tolerances: 2 LSB_x on positions,
    # that force term doubled + 4 LSB_f on forces (≤ 0.05 % of f_eq; the paper: well under 1 %).
    k_series = K_h * K_e / (K_h + K_e)
    tol_x = 2 * P0.LSB_x
    tol_f = 2 * k_series * P0.LSB_x + 4 * P0.LSB_f
    assert x_s == pytest.approx(x_eq, abs=tol_x)
    assert x_m == pytest.approx(x_eq, abs=tol_x)
    assert f_e == pytest.approx(f_eq, abs=tol_f)
    assert f_h == pytest.approx(f_eq, abs=tol_f)
    assert abs(f_h - f_e) < 1e-3 * f_e          # force tracking: better than 0.1 %
    # the wall law itself (SPEC §4), at rest: f_e = K_e·penetration
    assert f_e == pytest.approx(K_e * (x_s - x_w), abs=tol_f)


# --------------------------------------------------------------------------------------------
# 3. Free tracking, no saturation, peak contact forces (SPEC §4)
# --------------------------------------------------------------------------------------------
def test_free_motion_tracking(defaults: dict[str, RunResult]) -> None:
    phys, _, _ = arrays(defaults["free"])
    e = phys[:, X_M] - phys[:, X_S]
    rms = float(np.sqrt(np.mean(e**2)))
    assert 0.3e-6 < rms < 5e-6                   # "a few µm RMS"
    assert np.abs(phys[:, X_M]).max() == pytest.approx(10e-3, rel=0.02)  # it did move ±10 mm
    # the kernel's accumulator agrees with the trace
    assert defaults["free"].stats["sum_e2"] == pytest.approx(float(np.sum(e**2)), rel=1e-9)
    assert (phys[:, F_E] == 0).all()


@pytest.mark.parametrize("name", DEFAULT_NAMES)
def test_no_saturation(defaults: dict[str, RunResult], name: str) -> None:
    r = defaults[name]
    _, _, dac = arrays(r)
    assert r.stats["sat_steps"] == 0
    full_scale = 2 ** (P0.sensors.dac_bits - 1) - 1
    assert np.abs(dac).max() < full_scale
    assert np.abs(dac).max() * P0.LSB_f < P0.plant.f_max
    assert r.stats["peak_fm"] < P0.plant.f_max and r.stats["peak_fs"] < P0.plant.f_max


@pytest.mark.parametrize(("name", "f_spec"), [("soft", 1.8), ("hard", 2.0)])
def test_peak_contact_force(defaults: dict[str, RunResult], name: str, f_spec: float) -> None:
    sc = P0.scenario(name)
    assert sc.x_w is not None
    phys, _, _ = arrays(defaults[name])
    peak = float(phys[:, F_E].max())
    # the moves are slow (≥ 0.4 s): the peak is the quasi-static series-spring force at the
    # deepest hold, plus a small dynamic overshoot
    _, _, x_hd = contact_hold(sc)
    f_eq = sc.K_h * sc.K_e / (sc.K_h + sc.K_e) * (x_hd - sc.x_w)
    assert f_eq <= peak < 1.01 * f_eq
    assert peak == pytest.approx(f_spec, rel=0.02)
    assert defaults[name].stats["peak_fe"] == pytest.approx(peak, rel=1e-6)


# --------------------------------------------------------------------------------------------
# 4. Momentum and work balances (SPEC §1, §4: ZOH forces)
# --------------------------------------------------------------------------------------------
def test_momentum_balance(defaults: dict[str, RunResult]) -> None:
    """No wall: d/dt(m_m·v_m + m_s·v_s) = f_m + f_s + f_h."""
    phys, _, dac = arrays(defaults["free"])
    m_m, m_s = P0.plant.m_m, P0.plant.m_s
    momentum = m_m * phys[:, V_M] + m_s * phys[:, V_S]
    f_act = (dac[:, 0] + dac[:, 1]).astype(float) * P0.LSB_f    # constant over each period
    f_h = phys[:, F_H]
    impulse = f_act[:-1] * TS + 0.5 * (f_h[:-1] + f_h[1:]) * TS  # exact + trapezoid
    err = np.cumsum(impulse) - (momentum[1:] - momentum[0])
    scale = float(np.sum(np.abs(f_act)) * TS + np.sum(np.abs(f_h)) * TS)
    # the trapezoid error is ~Ts²/12·T·max|f̈_h| ≈ 1e-8 N·s at most; RK4 adds far less
    assert np.abs(err).max() < 1e-6 * scale
    # per 0.1 s window, relative to that window's impulses
    n = round(0.1 / TS)
    for k in range(0, len(impulse) - n, n):
        win = float(np.sum(np.abs(f_act[k:k + n])) * TS + np.sum(np.abs(f_h[k:k + n])) * TS)
        d_err = (np.sum(impulse[k:k + n]) - (momentum[k + n] - momentum[k]))
        assert abs(d_err) <= 1e-6 * win
    # with no wall the slave is in free flight: m_s·Δv_s over period k = f_s[k]·Ts, exactly
    dp_s = m_s * np.diff(phys[:, V_S])
    np.testing.assert_allclose(dp_s, dac[:-1, 1] * P0.LSB_f * TS, rtol=0,
                               atol=1e-9 * np.abs(dac[:, 1]).max() * P0.LSB_f * TS)


def test_slave_work_energy(defaults: dict[str, RunResult]) -> None:
    """Free slave: Δ(½·m_s·v_s²) = f_s·Δx_s per period (work of a constant force)."""
    phys, _, dac = arrays(defaults["free"])
    m_s = P0.plant.m_s
    d_kin = 0.5 * m_s * np.diff(phys[:, V_S] ** 2)
    work = dac[:-1, 1] * P0.LSB_f * np.diff(phys[:, X_S])
    # RK4 is exact for constant acceleration: only rounding remains
    assert np.abs(d_kin - work).max() < 1e-6 * np.abs(work).max()
    total = float(np.sum(np.abs(work)))
    for k0, k1 in ((5000, 30000), (30000, 60000), (0, len(work))):
        assert abs(np.sum(d_kin[k0:k1]) - np.sum(work[k0:k1])) < 1e-9 * total
        assert 0.5 * m_s * (phys[k1, V_S] ** 2 - phys[k0, V_S] ** 2) == pytest.approx(
            float(np.sum(work[k0:k1])), abs=1e-9 * total)


# --------------------------------------------------------------------------------------------
# 5. RK4 step size (SPEC §4: halving h changes positions by < 0.1 LSB_x)
# --------------------------------------------------------------------------------------------
def test_rk4_step_halving(defaults: dict[str, RunResult]) -> None:
    fine = {r.name: r for r in sim([run_of(P0, P0.scenario(n)) for n in DEFAULT_NAMES],
                                   nsub=4)}
    for name in DEFAULT_NAMES:
        phys2, codes2, _ = arrays(defaults[name])
        phys4, codes4, _ = arrays(fine[name])
        dx = np.abs(phys2[:, [X_M, X_S]] - phys4[:, [X_M, X_S]]) / P0.LSB_x
        flips = np.nonzero((codes2 != codes4).any(axis=1))[0]
        first = int(flips[0]) if len(flips) else len(dx)
        # Until the first ADC code differs, both runs see identical inputs, so the difference
        # is the integrator's alone: that is SPEC's requirement. Measured: ≤ 2e-8 LSB_x in
        # free motion; ≤ 0.0016 (soft) and 0.012 LSB_x (hard), which come from the contact
        # onset, where f_e jumps by B_e·v_s (0.35 N on the hard wall) inside a sub-step and
        # RK4 is locally first order (before the onset: ≤ 1e-10 LSB_x).
        assert dx[:first].max() < 0.1, name
        # A position within ~1e-11 m of a code boundary flips one code; from there the loops
        # differ by a one-step force spike per flip and the positions by a small, chaotic
        # amount that the loop keeps bounded (measured ≤ 0.079 LSB_x, codes ≤ 1 LSB): the
        # whole run also meets SPEC's bound.
        assert dx.max() < 0.1, name
        assert np.abs(codes2.astype(int) - codes4).max() <= 1, name


# --------------------------------------------------------------------------------------------
# 6. A batch does not couple its runs
# --------------------------------------------------------------------------------------------
def test_batch_equals_single_runs(defaults: dict[str, RunResult]) -> None:
    for name in DEFAULT_NAMES:
        (single,) = sim([run_of(P0, P0.scenario(name))])
        a, b = arrays(defaults[name]), arrays(single)
        assert single.steps == defaults[name].steps
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y), name
        assert single.stats == defaults[name].stats


# --------------------------------------------------------------------------------------------
# 7. Sensor noise: seeded, deterministic, σ in LSB_x (SPEC §4)
# --------------------------------------------------------------------------------------------
def test_noise_determinism_and_size() -> None:
    free = P0.scenario("free")
    sigma = 2.0
    noisy = dataclasses.replace(free, name="noisy7", noise_lsb=sigma, seed=7)
    other = dataclasses.replace(noisy, name="noisy8", seed=8)
    first = sim([run_of(P0, noisy), run_of(P0, other), run_of(P0, free)])
    (again,) = sim([run_of(P0, noisy)])
    a, b, clean = (arrays(r) for r in first)
    for x, y in zip(a, arrays(again), strict=True):
        assert np.array_equal(x, y)              # same seed: identical traces
    assert not np.array_equal(a[1], b[1])        # another seed: other codes
    assert np.mean(a[1][:1000] == b[1][:1000]) < 0.5
    # The ADC model with noise (SPEC §4), against noise drawn here from
    # Generator(PCG64(seed)), master then slave each step: code = ⌊x/LSB_x + σ·n + ½⌋.
    n = np.random.Generator(np.random.PCG64(7)).standard_normal((len(a[0]), 2))
    expected = np.floor(a[0][:, [X_M, X_S]] / P0.LSB_x + sigma * n + 0.5)
    assert np.mean(expected != a[1]) < 1e-5      # exact up to float ties (measured: 0)
    # Early on (before the loops diverge: the plant has moved < 1 LSB_x in 300 steps) the
    # noisy codes differ from the clean run's by the noise: σ_eff² = σ² + 1/12 (rounding).
    k = 300
    assert np.abs(a[0][:k, [X_M, X_S]]).max() < P0.LSB_x
    d = (a[1][:k] - clean[1][:k]).astype(float)
    drawn = float(np.std(sigma * n[:k]))         # this seed's sample σ (≈ 1.85)
    assert float(np.std(d)) == pytest.approx(math.hypot(drawn, math.sqrt(1 / 12)), rel=0.1)
    assert float(np.std(d)) == pytest.approx(sigma, rel=0.2)
    assert abs(float(np.mean(d))) < 0.5


# --------------------------------------------------------------------------------------------
# 8. One period of computation delay (SPEC §2, delay_steps = 1)
# --------------------------------------------------------------------------------------------
def test_delay_one_step() -> None:
    pd = dataclasses.replace(P0, controller=Controller(delay_steps=1))
    free = P0.scenario("free")
    (r,) = sim([run_of(pd, free)])
    phys, _, dac = arrays(r)
    e = phys[:, X_M] - phys[:, X_S]
    assert float(np.sqrt(np.mean(e**2))) < 5e-6      # still tracks to a few µm: stable
    tail = phys[:, X_M][-round(0.1 / TS):]
    assert np.abs(tail).max() < 50e-6 and np.abs(e[-round(0.1 / TS):]).max() < 2e-6
    assert r.stats["sat_steps"] == 0
    # timing: free slave, m_s·Δv_s over period k = dac_s[k−1]·LSB_f·Ts (and 0 at k = 0)
    dp_s = P0.plant.m_s * np.diff(phys[:, V_S])
    applied = np.concatenate([[0], dac[:-2, 1]]) * P0.LSB_f * TS
    scale = np.abs(applied).max()
    np.testing.assert_allclose(dp_s, applied, rtol=0, atol=1e-9 * scale)
    # ... and not dac_s[k] (the check discriminates: the codes change from step to step)
    same_step = dac[:-1, 1] * P0.LSB_f * TS
    assert np.abs(dp_s - same_step).max() > 100 * 1e-9 * scale

