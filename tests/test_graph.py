"""The controller graph: structure, and its algebra against SPEC §2 written independently."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxp_bilateral.controllers import build_graph
from fxp_bilateral.engines.reference import float_run
from fxp_bilateral.engines.sim import FloatController, open_loop
from fxp_bilateral.model.builder import GraphBuilder
from fxp_bilateral.model.graph import Graph, Node, Op
from fxp_bilateral.params import Params

from .helpers import stress_codes


def test_graph_order_and_names() -> None:
    g = build_graph(Params())
    names = [n.name for n in g]
    for sig in ("x_m", "v_m", "z_m", "fh_hat", "fe_hat", "ueq_c", "ueq_d", "i_c", "i_d",
                "u_c", "u_d", "f_m", "f_s", "dac_m", "dac_s"):
        assert sig in names
    assert g.outputs == ("dac_m", "dac_s")
    assert [n.name for n in g.inputs] == ["code_m", "code_s"]
    # every register holds a node computed in the step; the primed one is x_prev
    assert {d.name for d in g.delays if d.prime} == {"x_m_prev", "x_s_prev"}
    # 23 products (SPEC §8 counts 17-19 with LSB folding; this graph keeps x and f explicit)
    assert len(g.of(Op.MUL)) == 23


def test_graph_rejects_bad_structure() -> None:
    with pytest.raises(ValueError, match="reads"):
        Graph((Node("a", Op.ADD, ("b", "b")), Node("b", Op.CONST, value=1.0)), ("a",))
    with pytest.raises(ValueError, match="duplicate"):
        Graph((Node("a", Op.CONST, value=1.0), Node("a", Op.CONST, value=2.0)), ("a",))
    with pytest.raises(ValueError, match="operands"):
        Node("a", Op.MUL, ("b",))
    with pytest.raises(ValueError, match="chains of registers"):
        Graph((Node("c", Op.CONST, value=1.0), Node("r1", Op.DELAY, ("s",)),
               Node("r2", Op.DELAY, ("r1",)), Node("s", Op.ADD, ("r2", "c"))), ("s",))
    b = GraphBuilder()
    b.const("c", 1.0)
    b.delay("r", "s")  # feedback register: allowed before its source
    b.output("s", Op.ADD, "r", "c", bits=16)
    assert b.build(("s",)).index("r") < b.build(("s",)).index("s")


def spec_controller(p: Params, codes: np.ndarray) -> dict[str, np.ndarray]:
    """SPEC §2 steps 1-9 literally (α, β form, not the graph's delta form), float64."""
    c = p.controller
    Ts, LSB_x, LSB_f = c.Ts, p.LSB_x, p.LSB_f
    alpha, beta = math.exp(-c.omega_v * Ts), math.exp(-c.g * Ts)
    m = {"m": p.m_m_nom, "s": p.m_s_nom}
    x_prev = {"m": None, "s": None}
    v = {"m": 0.0, "s": 0.0}
    z = {"m": 0.0, "s": 0.0}
    f_prev = {"m": 0.0, "s": 0.0}
    i_c = i_d = 0.0
    out: dict[str, list[float]] = {k: [] for k in ("v_m", "z_m", "fh_hat", "fe_hat", "u_c",
                                                   "u_d", "f_m", "f_s", "dac_m", "dac_s")}
    for cm, cs in codes:
        x = {"m": cm * LSB_x, "s": cs * LSB_x}
        fext = {}
        for i in "ms":
            xp = x[i] if x_prev[i] is None else x_prev[i]
            v[i] = alpha * v[i] + (1 - alpha) / Ts * (x[i] - xp)
            z[i] = beta * z[i] + (1 - beta) * (f_prev[i] + c.g * m[i] * v[i])
            fext[i] = c.g * m[i] * v[i] - z[i]
            x_prev[i] = x[i]
        fh_hat, fe_hat = fext["m"], -fext["s"]
        y_d, dy_c, dy_d = x["m"] - x["s"], v["m"] + v["s"], v["m"] - v["s"]
        ueq_c = (fh_hat - fe_hat) / c.M_c
        ueq_d = -(c.k_v * dy_d + c.k_p * y_d)
        i_c += Ts * ueq_c
        i_d += Ts * ueq_d
        u_c = ueq_c + c.D * (i_c - dy_c)
        u_d = ueq_d + c.D * (i_d - dy_d)
        f = {"m": m["m"] * (u_c + u_d) / 2, "s": m["s"] * (u_c - u_d) / 2}
        for i in "ms":
            fs = max(-p.plant.f_max, min(p.plant.f_max, f[i]))
            code = max(-32768, min(32767, math.floor(fs / LSB_f + 0.5)))
            f_prev[i] = code * LSB_f
            out[f"dac_{i}"].append(code)
            out[f"f_{i}"].append(f[i])
        for k, val in (("v_m", v["m"]), ("z_m", z["m"]), ("fh_hat", fh_hat),
                       ("fe_hat", fe_hat), ("u_c", u_c), ("u_d", u_d)):
            out[k].append(val)
    return {k: np.array(val) for k, val in out.items()}


def test_graph_algebra_matches_spec_section_2() -> None:
    """The delta-form graph equals SPEC §2 step by step (float64 rounding apart)."""
    p = Params()
    g = build_graph(p)
    # smooth but lively codes: a sine sweep on both sides, slave lagging
    k = np.arange(4000)
    codes = np.stack([3000 * np.sin(2 * np.pi * k / 1500.0),
                      2900 * np.sin(2 * np.pi * (k - 40) / 1500.0)], axis=1).round().astype(int)
    names = ["v_m", "z_m", "fh_hat", "fe_hat", "u_c", "u_d", "f_m", "f_s"]
    probe: dict[str, list[float]] = {n: [] for n in names}
    dac = np.array(float_run(g, [tuple(c) for c in codes], probe=probe))
    ref = spec_controller(p, codes)
    for n in names:
        got = np.array(probe[n])
        scale = np.max(np.abs(ref[n]))
        assert scale > 0
        np.testing.assert_allclose(got, ref[n], rtol=0, atol=1e-9 * scale, err_msg=n)
    # DAC codes agree except where f/LSB_f sits within float noise of a rounding tie
    diff = np.abs(dac - np.stack([ref["dac_m"], ref["dac_s"]], axis=1))
    assert diff.max() <= 1 and np.count_nonzero(diff) <= 2


def test_compiled_float_engine_equals_reference_evaluator() -> None:
    """numba float engine == node-by-node evaluator, integer DAC codes (same arithmetic)."""
    p = Params()
    g = build_graph(p)
    codes = stress_codes(3000)
    ref = np.array(float_run(g, [tuple(c) for c in codes]))
    out, *_ = open_loop(FloatController(g), [codes])
    assert np.array_equal(out[0], ref)
