"""The paper's controller as one dataflow graph (paper eqs. 25–30, 35–36, 48, 50–54).

Built once from the parameters; the first-order filters of steps 2–3 are written in delta
form, y += c·(u − y), so their DC gain stays exactly 1 when c is quantized. Algebraically
the graph is the controller of docs/reference.md step by step:

    v[k] = α·v[k−1] + (1−α)/Ts·(x[k] − x[k−1])  ⇔  v += c_v·((x − x_prev)/Ts − v),  c_v = 1−α
    z[k] = β·z[k−1] + (1−β)·(f[k−1] + g·m·v)    ⇔  z += c_z·(f_prev + g·m·v − z),   c_z = 1−β
"""

from __future__ import annotations

import math

from ..params import Params
from .graph import Graph, GraphBuilder, IoFormat, Op

#: the DAC-code outputs of the graph, master then slave
OUTPUTS = ("dac_m", "dac_s")
#: the ADC-code inputs, master then slave
INPUTS = ("code_m", "code_s")


def controller_constants(p: Params) -> dict[str, float]:
    """The graph's constants, exact (float64) values, from the parameters."""
    c = p.controller
    alpha = math.exp(-c.omega_v * c.Ts)
    beta = math.exp(-c.g * c.Ts)
    return {
        "LSB_x": p.LSB_x,                 # step 1: x = code·LSB_x
        "inv_Ts": 1.0 / c.Ts,             # step 2: raw velocity (x − x_prev)/Ts
        "c_v": -math.expm1(-c.omega_v * c.Ts),  # 1 − α, delta-form velocity filter
        "gm_m": c.g * p.m_m_nom,          # step 3: g·m_m (observer)
        "gm_s": c.g * p.m_s_nom,          # g·m_s
        "c_z": -math.expm1(-c.g * c.Ts),  # 1 − β, delta-form observer low-pass
        "inv_M_c": 1.0 / c.M_c,           # step 5: ueq_c = (fh_hat − fe_hat)/M_c
        "k_v": c.k_v,                     # step 5: ueq_d = −(k_v·dy_d + k_p·y_d)
        "k_p": c.k_p,
        "Ts": c.Ts,                       # step 6: integrators (forward Euler)
        "D": c.D,                         # step 7: eqs. 50–51
        "hm_m": p.m_m_nom / 2.0,          # step 8: f_m = m_m·(u_c + u_d)/2  (eq. 52)
        "hm_s": p.m_s_nom / 2.0,          # f_s = m_s·(u_c − u_d)/2
        "f_max": p.plant.f_max,           # step 9: saturate to ±f_max
        "inv_LSB_f": 1.0 / p.LSB_f,       # code = round(f/LSB_f)
        "LSB_f": p.LSB_f,                 # f[k−1] as the DAC code represents it
    } | {"_alpha": alpha, "_beta": beta}


def build_graph(p: Params) -> Graph:
    """The controller as a :class:`Graph` (evaluation order, documented names)."""
    k = controller_constants(p)
    b = GraphBuilder()
    adc, dac = p.sensors.adc_bits, p.sensors.dac_bits
    b.input("code_m", adc, "ADC code of the master position")
    b.input("code_s", adc, "ADC code of the slave position")
    docs = {
        "LSB_x": "ADC resolution [m] (step 1)", "inv_Ts": "1/Ts (step 2: velocity filter)",
        "c_v": "1−α, α = exp(−ω_v·Ts) (step 2, delta form)",
        "gm_m": "g·m_m (step 3, eq. 54)", "gm_s": "g·m_s (step 3, eq. 54)",
        "c_z": "1−β, β = exp(−g·Ts) (step 3, delta form)",
        "inv_M_c": "1/M_c (step 5, eqs. 35–36, 48)",
        "k_v": "velocity gain (step 5, eq. 35)", "k_p": "position gain (step 5, eq. 35)",
        "Ts": "control period (step 6, eqs. 50–51)", "D": "SMC robustness gain (eqs. 50–51)",
        "hm_m": "m_m/2 (eq. 52)", "hm_s": "m_s/2 (eq. 52)", "f_max": "thrust limit (step 9)",
        "inv_LSB_f": "1/LSB_f (step 9)", "LSB_f": "DAC resolution [N] (step 9)",
    }
    for name, doc in docs.items():
        b.const(name, k[name], doc)

    for i in ("m", "s"):
        side = "master" if i == "m" else "slave"
        b.group = "position"
        b.op(f"x_{i}", Op.MUL, "LSB_x", f"code_{i}", doc=f"{side} position (step 1)")
        b.delay(f"x_{i}_prev", f"x_{i}", prime=True,
                doc="x[k−1]; x[−1] = x[0] (step 2: velocity filter)")
        b.op(f"dx_{i}", Op.SUB, f"x_{i}", f"x_{i}_prev",
             doc="x[k] − x[k−1] (step 2: velocity filter)")
        b.group = "velocity"
        b.op(f"r_{i}", Op.MUL, "inv_Ts", f"dx_{i}", doc="raw velocity (x[k]−x[k−1])/Ts")
        b.delay(f"v_{i}_prev", f"v_{i}", doc="v[k−1]")
        b.op(f"ev_{i}", Op.SUB, f"r_{i}", f"v_{i}_prev", doc="velocity filter error")
        b.op(f"dv_{i}", Op.MUL, "c_v", f"ev_{i}", doc="(1−α)·(r − v[k−1])")
        b.op(f"v_{i}", Op.ADD, f"v_{i}_prev", f"dv_{i}",
             doc=f"{side} velocity (step 2: velocity filter)")
        b.group = "observer"
        b.op(f"p_{i}", Op.MUL, f"gm_{i}", f"v_{i}", doc="g·m·v (step 3, eq. 54)")
        b.delay(f"f_{i}_prev", f"fq_{i}", doc="f[k−1] as the DAC code represents it")
        b.op(f"w_{i}", Op.ADD, f"f_{i}_prev", f"p_{i}", doc="f[k−1] + g·m·v (step 3, eq. 54)")
        b.delay(f"z_{i}_prev", f"z_{i}", doc="z[k−1]")
        b.op(f"ez_{i}", Op.SUB, f"w_{i}", f"z_{i}_prev", doc="observer low-pass error")
        b.op(f"dz_{i}", Op.MUL, "c_z", f"ez_{i}", doc="(1−β)·(w − z[k−1])")
        b.op(f"z_{i}", Op.ADD, f"z_{i}_prev", f"dz_{i}", doc="observer state (step 3, eq. 54)")
        if i == "m":
            b.op("fh_hat", Op.SUB, "p_m", "z_m", doc="f̂_h = f̂ext_m = g·m_m·v_m − z_m (eq. 54)")
        else:
            b.op("fe_hat", Op.SUB, "z_s", "p_s", doc="f̂_e = −f̂ext_s = z_s − g·m_s·v_s (eq. 54)")

    b.group = "modes"
    b.op("y_d", Op.SUB, "x_m", "x_s", doc="differential position (step 4, eqs. 25–30)")
    b.op("dy_c", Op.ADD, "v_m", "v_s", doc="common velocity (step 4, eqs. 25–30)")
    b.op("dy_d", Op.SUB, "v_m", "v_s", doc="differential velocity (step 4, eqs. 25–30)")
    b.group = "ueq"
    b.op("df_hat", Op.SUB, "fh_hat", "fe_hat", doc="f̂_h − f̂_e (step 5, eqs. 35–36, 48)")
    b.op("ueq_c", Op.MUL, "inv_M_c", "df_hat",
         doc="(f̂_h − f̂_e)/M_c (step 5, eqs. 35–36, 48)")
    b.op("kv_dy_d", Op.MUL, "k_v", "dy_d", doc="k_v·ẏ_d (step 5, eqs. 35–36, 48)")
    b.op("kp_y_d", Op.MUL, "k_p", "y_d", doc="k_p·y_d (step 5, eqs. 35–36, 48)")
    b.op("pd_d", Op.ADD, "kv_dy_d", "kp_y_d", doc="k_v·ẏ_d + k_p·y_d")
    b.op("ueq_d", Op.NEG, "pd_d", doc="−(k_v·ẏ_d + k_p·y_d) (step 5, eqs. 35–36, 48)")
    b.group = "integrator"
    b.delay("i_c_prev", "i_c", doc="i_c[k−1]")
    b.op("di_c", Op.MUL, "Ts", "ueq_c", doc="Ts·ueq_c (step 6, eqs. 50–51)")
    b.op("i_c", Op.ADD, "i_c_prev", "di_c", doc="∫ueq_c (step 6, eqs. 50–51)")
    b.delay("i_d_prev", "i_d", doc="i_d[k−1]")
    b.op("di_d", Op.MUL, "Ts", "ueq_d", doc="Ts·ueq_d (step 6, eqs. 50–51)")
    b.op("i_d", Op.ADD, "i_d_prev", "di_d", doc="∫ueq_d (step 6, eqs. 50–51)")
    b.group = "smc"
    b.op("s_c", Op.SUB, "i_c", "dy_c", doc="∫ueq_c − ẏ_c (eq. 50)")
    b.op("Ds_c", Op.MUL, "D", "s_c", doc="D·(∫ueq_c − ẏ_c)")
    b.op("u_c", Op.ADD, "ueq_c", "Ds_c", doc="common-mode control (eq. 50)")
    b.op("s_d", Op.SUB, "i_d", "dy_d", doc="∫ueq_d − ẏ_d (eq. 51)")
    b.op("Ds_d", Op.MUL, "D", "s_d", doc="D·(∫ueq_d − ẏ_d)")
    b.op("u_d", Op.ADD, "ueq_d", "Ds_d", doc="differential-mode control (eq. 51)")
    b.group = "force"
    b.op("u_cpd", Op.ADD, "u_c", "u_d", doc="u_c + u_d (eq. 52)")
    b.op("u_cmd", Op.SUB, "u_c", "u_d", doc="u_c − u_d (eq. 52)")
    b.op("f_m", Op.MUL, "hm_m", "u_cpd", doc="f_m = m_m·(u_c + u_d)/2 (eq. 52)")
    b.op("f_s", Op.MUL, "hm_s", "u_cmd", doc="f_s = m_s·(u_c − u_d)/2 (eq. 52)")
    for i in ("m", "s"):
        b.group = "force"
        b.op(f"fc_{i}", Op.CLAMP, f"f_{i}", "f_max", doc="saturate to ±f_max (step 9)")
        b.op(f"dac_{i}", Op.MUL, "inv_LSB_f", f"fc_{i}", io=IoFormat(dac, float_quantize=True),
             group="io", doc="DAC code = round(f/LSB_f), saturated (step 9)")
        b.op(f"fq_{i}", Op.MUL, "LSB_f", f"dac_{i}", doc="force the DAC code represents")
    return b.build(OUTPUTS)
