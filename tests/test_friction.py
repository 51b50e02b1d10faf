"""Coulomb friction in the plant, and the friction-compensated controller ``smc_fc``.

The plant's friction is checked against closed-form motion under a constant force (the RK4
sub-step integrates a constant acceleration exactly): sticking below F_c, sliding at
(f − F_c)/m beyond it, stopping within a sub-step of the analytic time and staying stopped.
The controller is checked against what friction physically does to a transparent
teleoperator: the operator feels both motors' friction, 2·F_c, while they slide.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fxp_bilateral.analysis.report import analyze
from fxp_bilateral.controllers import build_graph
from fxp_bilateral.engines import physics
from fxp_bilateral.engines.sim import FloatController, Run, simulate
from fxp_bilateral.load import config_from_dict
from fxp_bilateral.metrics import scenario_metrics
from fxp_bilateral.model.graph import BOOLEAN, Op
from fxp_bilateral.params import Params, Plant
from fxp_bilateral.pipeline import Pipeline

M = 0.035
F_C = 0.1
TS = 20e-6
NSUB = 2


def slave_periods(f_s: float, v0: float, periods: int) -> tuple[list[float], list[float]]:
    """The plant's slave side alone (no wall), a constant motor force f_s, from v0 at 0:
    positions and velocities after each period (the kernel's own period function)."""
    P = np.zeros((1, physics.N_PLANT))
    P[0, physics.Pl.M_M] = P[0, physics.Pl.M_S] = M
    P[0, physics.Pl.F_C] = F_C
    SEG = np.array([[[0.0, 1.0, 0.0, 0.0]]])  # the hand holds 0 (the master is irrelevant)
    W = np.zeros(physics.N_WORK)
    W[physics.Wk.VS] = v0
    W[physics.Wk.FAS] = f_s
    xs, vs = [], []
    for k in range(periods):
        physics._plant_period(SEG, 0, 1, k * TS, TS, NSUB, W, P)
        xs.append(float(W[physics.Wk.XS]))
        vs.append(float(W[physics.Wk.VS]))
    return xs, vs


def test_below_the_friction_force_the_motor_sticks() -> None:
    xs, vs = slave_periods(0.9 * F_C, 0.0, 500)
    assert max(map(abs, xs)) == 0.0 and max(map(abs, vs)) == 0.0


def test_beyond_it_the_motor_slides_at_the_net_acceleration() -> None:
    """f > F_c from rest: a = (f − F_c)/m, v = a·t, x = a·t²/2 (RK4 exact for it)."""
    f = 0.3
    xs, vs = slave_periods(f, 0.0, 200)
    a = (f - F_C) / M
    for k in (0, 9, 199):
        t = (k + 1) * TS
        assert vs[k] == pytest.approx(a * t, rel=1e-12)
        assert xs[k] == pytest.approx(0.5 * a * t * t, rel=1e-12)


def test_friction_stops_a_sliding_motor_and_holds_it() -> None:
    """From v0 with no force: deceleration F_c/m, stop at t* = v0·m/F_c, x* = v0·t*/2; then
    at rest for good (the force at rest, 0, is within ±F_c)."""
    v0 = 0.02
    t_stop = v0 * M / F_C
    n = int(math.ceil(t_stop / TS)) + 400
    xs, vs = slave_periods(0.0, v0, n)
    k_stop = next(k for k, v in enumerate(vs) if v == 0.0)
    h = TS / NSUB
    assert abs((k_stop + 1) * TS - t_stop) <= TS + h  # stopped within the sub-step it crossed
    assert xs[-1] == pytest.approx(0.5 * v0 * t_stop, rel=2 * h / t_stop)
    assert all(v == 0.0 for v in vs[k_stop:]) and len(set(xs[k_stop:])) == 1
    assert all(v > 0.0 for v in vs[:k_stop])  # no reversal: friction does not push back


def test_a_force_against_the_motion_reverses_it_through_a_stop() -> None:
    f = -0.3
    xs, vs = slave_periods(f, 0.02, 400)
    assert min(vs) < 0.0  # reversed
    # decelerating with (f − F_c)/m while moving forward, accelerating with (f + F_c)/m back
    k0 = next(k for k, v in enumerate(vs) if v <= 0.0)
    assert vs[k0 + 50] - vs[k0 + 40] == pytest.approx(10 * TS * (f + F_C) / M, rel=1e-9)
    assert vs[5] - vs[4] == pytest.approx(TS * (f - F_C) / M, rel=1e-9)


# --- the closed loop -----------------------------------------------------------------------------
def with_friction(fc: float) -> Params:
    p = Params()
    return dataclasses.replace(p, plant=dataclasses.replace(p.plant, f_coulomb=fc))


def free_metrics(p: Params, controller: str) -> dict[str, float]:
    p = dataclasses.replace(p, controller=dataclasses.replace(p.controller, name=controller))
    (r,) = simulate([Run(p, p.scenario("free"), FloatController(build_graph(p)))])
    return scenario_metrics(r)


def test_the_operator_feels_both_motors_friction_and_smc_fc_removes_most_of_it() -> None:
    """Free motion, F_c = 0.1 N per motor: with the paper's controller the hand pushes
    against 2·F_c = 0.2 N while the motors slide (the force error's peak sits there, and its
    RMS near it, the motors sliding most of the time); the compensated controller brings the
    RMS back within 2× of the frictionless one."""
    smc = free_metrics(with_friction(F_C), "smc")
    fc = free_metrics(with_friction(F_C), "smc_fc")
    base = free_metrics(Params(), "smc")
    assert 2 * F_C * 0.8 < smc["force_err_rms_mN"] / 1e3 < 2 * F_C
    assert smc["force_err_max_mN"] / 1e3 > 2 * F_C
    assert fc["force_err_rms_mN"] < 2.0 * base["force_err_rms_mN"]
    assert fc["force_err_rms_mN"] < 0.2 * smc["force_err_rms_mN"]
    assert fc["pos_err_rms_um"] < 0.6 * smc["pos_err_rms_um"]


def test_without_friction_smc_fc_is_the_paper_controller() -> None:
    """F_c = 0: no compensation; the contact schedule changes the metrics by < 1 %."""
    a, b = free_metrics(Params(), "smc"), free_metrics(Params(), "smc_fc")
    assert b["pos_err_rms_um"] == pytest.approx(a["pos_err_rms_um"], rel=0.01)
    assert b["force_err_rms_mN"] == pytest.approx(a["force_err_rms_mN"], rel=0.01)


def test_smc_fc_uses_every_kind_of_nonlinear_cell() -> None:
    g = build_graph(dataclasses.replace(with_friction(F_C), controller=dataclasses.replace(
        Params().controller, name="smc_fc")))
    ops = {n.op for n in g}
    assert {Op.ABS, Op.MIN, Op.MAX, Op.SELECT, Op.AND, Op.OR, Op.NOT, Op.TVAL, Op.TDELTA,
            Op.TFRAC} <= ops
    assert len(ops & BOOLEAN - {Op.AND, Op.OR, Op.NOT}) >= 4  # comparisons
    assert any(n.op is Op.DELAY and g.is_boolean(n.name) for n in g)  # the contact state


def test_friction_config_is_validated() -> None:
    from fxp_bilateral.errors import UserError

    cfg = config_from_dict({"plant": {"f_coulomb": 0.0}}, "f.toml")
    assert cfg.params.plant == Plant()
    with pytest.raises(UserError, match=r"\[plant\]\.f_coulomb = -0.1 must be ≥ 0"):
        config_from_dict({"plant": {"f_coulomb": -0.1}}, "f.toml")
    with pytest.raises(UserError, match="f_off = 0.1 must be below f_on"):
        config_from_dict({"smc_fc": {"f_off": 0.1, "f_on": 0.05}}, "f.toml")


def test_analyze_linearizes_smc_fc_at_each_operating_point() -> None:
    cfg = config_from_dict({"plant": {"f_coulomb": F_C}, "controller": {"name": "smc_fc"}},
                           "f.toml")
    a = analyze(Pipeline(cfg), limit_cycles=False)
    data = a.to_json()
    lin = data["linearized"]["scenarios"]
    assert set(lin) == {"free", "soft", "hard"}
    # at rest at the end of the longest hold: the compensation in its dead zone
    for name in lin:
        assert lin[name]["nodes"]["fcomp_m"].startswith("branch k_zero")
    assert lin["hard"]["nodes"]["in_contact"] == "true" and \
        lin["free"]["nodes"]["in_contact"] == "false"
    assert "not linear" in a.format() and all(
        c["spectral_radius"] < 1.0 for c in data["cases"].values())


# --- a tolerance a switching controller can meet ------------------------------------------------
def _fc(wl: int | None = None) -> Pipeline:
    doc: dict[str, object] = {"controller": {"name": "smc_fc"}, "plant": {"f_coulomb": 0.1}}
    if wl is not None:
        doc["types"] = {"default": {"wl": wl}}
    return Pipeline(config_from_dict(doc, "fc.toml"))


def test_a_switching_controller_meets_the_figures_tolerance_a_broken_one_fails_both() -> None:
    """smc_fc (friction compensation by the velocity's sign and a contact schedule) at
    18 bits: its contact flag and friction sign flip a period apart in fixed and float, so
    the largest differences fail by ~100 DAC LSB, while it tracks as the float reference
    does (figures within 10 %). At 12 bits it really breaks: both fail."""
    from fxp_bilateral.explore.evaluate import evaluate
    from fxp_bilateral.stages.simulation import simulate as run_sim
    from fxp_bilateral.tolerance import parse_tolerance

    ok, broken = _fc(18), _fc(12)
    figures = parse_tolerance("figures=0.1", ok.cfg.params.tolerance)
    assert figures.figures == 0.1 and figures.adc == 2.0
    strict = run_sim(ok, "all", "fixed")
    assert strict.verdict is not None and not strict.verdict.ok
    assert strict.verdict.worst["dac"] > 50  # the switching
    loose = run_sim(ok, "all", "fixed", "figures=0.1")
    assert loose.verdict is not None and loose.verdict.ok, loose.verdict.line()
    assert "figures within 10 % of the float reference's" in loose.verdict.line()
    for tol in (None, "figures=0.1"):
        v = run_sim(broken, "all", "fixed", tol).verdict
        assert v is not None and not v.ok
    bad = run_sim(broken, "all", "fixed", "figures=0.1").verdict
    assert bad is not None and any("position error RMS" in f for f in bad.failures)
    # the exploration judges alike (sweep, optimize: DesignFigures.meets)
    scs = list(ok.cfg.params.scenarios)
    f_ok, f_broken = evaluate(ok, [ok.design, broken.design], scs)
    assert f_ok.meets(figures) and not f_ok.meets(ok.cfg.params.tolerance)
    assert not f_broken.meets(figures)


def test_the_figures_tolerance_is_written_only_when_used() -> None:
    """[tolerance] figures round-trips through a config; off (0) it is not written, so
    every existing config keeps its bytes and its hash."""
    from fxp_bilateral.config import config_to_toml, parse_config

    text = config_to_toml(_fc().cfg)
    assert "figures" not in text
    doc = {"controller": {"name": "smc_fc"}, "tolerance": {"figures": 0.05}}
    cfg = config_from_dict(doc, "fc.toml")
    assert cfg.params.tolerance.figures == 0.05
    import tomllib

    again = parse_config(tomllib.loads(config_to_toml(cfg)), "again.toml")
    assert again.params.tolerance == cfg.params.tolerance


def test_figures_reports_the_differences_without_judging_them() -> None:
    """Review finds: under figures the simulate rows marked '(> 2)' against adc/dac (not
    judged there), and --tolerance adc=…,dac=… over a config with figures was silently
    ignored; an explicit adc/dac now asks for the largest differences again."""
    from fxp_bilateral.params import Tolerance
    from fxp_bilateral.stages.simulation import simulate as run_sim
    from fxp_bilateral.stages.simulation import simulation_table
    from fxp_bilateral.tolerance import parse_tolerance

    loose = run_sim(_fc(18), "all", "fixed", "figures=0.1")
    assert loose.verdict is not None and loose.verdict.ok
    assert "(> " not in simulation_table(loose)
    strict = run_sim(_fc(18), "all", "fixed")
    assert "(> 2)" in simulation_table(strict)
    base = Tolerance(figures=0.1)
    assert parse_tolerance("adc=3,dac=40", base).figures == 0.0
    assert parse_tolerance("overflow=1", base).figures == 0.1


def test_the_beyond_tolerance_counts_steps_alike_in_simulate_and_the_exploration() -> None:
    """beyond=SHARE: per run the steps with a position difference above adc (closed loop)
    and a force difference above dac (open loop) counted; the exploration kernel's counts
    equal those of the recorded traces (numpy), and the verdict fails exactly the runs whose
    share exceeds it."""
    from fxp_bilateral.engines.sim import open_loop
    from fxp_bilateral.explore.evaluate import evaluate
    from fxp_bilateral.stages.simulation import simulate as run_sim
    from fxp_bilateral.tolerance import parse_tolerance

    pipe = _fc(18)
    tol = parse_tolerance("beyond=0.05", pipe.cfg.params.tolerance)
    assert (tol.beyond, tol.adc, tol.dac, tol.figures) == (0.05, 2.0, 8.0, 0.0)
    sim = run_sim(pipe, "all", "fixed", tol)
    fixed, ref = sim.results, sim.reference_results
    assert ref is not None
    dac_float, *_ = open_loop(pipe.float_model, [r.codes for r in fixed])
    counts = {}
    for fx, fl, df in zip(fixed, ref, dac_float, strict=True):
        pos = np.abs(fx.codes.astype(int) - fl.codes).max(axis=1) > tol.adc
        force = np.abs(fx.dac.astype(int) - df).max(axis=1) > tol.dac
        counts[fx.name] = (int(pos.sum()), int(force.sum()), fx.steps)
        m = sim.metrics(fx.name)
        assert (m["pos_beyond_steps"], m["force_beyond_steps"]) == counts[fx.name][:2]
    figs = evaluate(pipe, [pipe.design], pipe.scenarios, counted=tol)[0]
    assert {r.scenario: (r.pos_beyond_steps, r.force_beyond_steps, r.steps)
            for r in figs.runs} == counts
    over = {n for n, (p, f, s) in counts.items() if max(p, f) > 0.05 * s}
    assert over  # this design fails it on some scenario, and exactly there
    assert sim.verdict is not None and not sim.verdict.ok
    assert {f.split(":")[0] for f in sim.verdict.failures} == over
    assert figs.meets(tol) == sim.verdict.ok
    loose = parse_tolerance("beyond=0.5", pipe.cfg.params.tolerance)
    assert figs.meets(loose) == all(max(p, f) <= 0.5 * s for p, f, s in counts.values())


def test_beyond_is_a_share_and_written_only_when_used() -> None:
    import tomllib

    from fxp_bilateral.config import config_to_toml, parse_config
    from fxp_bilateral.errors import UserError
    from fxp_bilateral.params import Tolerance
    from fxp_bilateral.tolerance import parse_tolerance

    assert "beyond" not in config_to_toml(_fc().cfg)
    cfg = config_from_dict({"tolerance": {"beyond": 0.02}}, "b.toml")
    again = parse_config(tomllib.loads(config_to_toml(cfg)), "again.toml")
    assert again.params.tolerance.beyond == 0.02
    for bad in ({"tolerance": {"beyond": 1.0}}, {"tolerance": {"beyond": -0.1}}):
        with pytest.raises(UserError, match="beyond"):
            config_from_dict(bad, "b.toml")
    with pytest.raises(UserError, match="beyond = 2 is a share"):
        parse_tolerance("beyond=2", Tolerance())
    base = Tolerance(beyond=0.01)
    assert parse_tolerance("adc=3", base).beyond == 0.0  # adc alone: the largest again
    assert parse_tolerance("adc=3,beyond=0.02", base) == Tolerance(adc=3, beyond=0.02)
