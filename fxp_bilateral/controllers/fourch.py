"""The paper's practical 4-channel architecture (paper eqs. 16–21), the baseline the
sliding-mode design is argued against, on the same sensing: positions from the ADC codes,
velocities from the same filter, f_h and f_e from the same reaction-force observers (eq. 54),
the same saturation and DAC quantization.

Control law (eqs. 16–17 with the channel controllers of eq. 19: C_4 = C_m^p, C_1 = C_s^p,
C_2 = C̄_m^f, C_3 = C̄_s^f, C̄^f = 1 + C^f), in the plant convention of eq. 24
(m_m·ẍ_m = f_m + f_h, m_s·ẍ_s = f_s − f_e):

    f_m = −C_m^p·(x_m − x_s) + C_m^f·f̂_h − C̄_m^f·f̂_e
    f_s = +C_s^p·(x_m − x_s) + C̄_s^f·f̂_h − C_s^f·f̂_e,      C_i^p = Kp_i + Kv_i·s

(eq. 17 is printed with the slave's force terms of the opposite sign, the convention where the
slave's force is counted positive toward the environment; with eq. 24 this is the sign that
makes eq. 21 decouple the modes.)

Default gains (``[4ch]`` keys left out), from the sliding-mode controller's ``[controller]``
so that the two controllers are compared on the same targets:

* Differential mode. With ideal force sensing the force terms cancel in ẍ_m − ẍ_s when
  C̄_m^f/m_m = C̄_s^f/m_s (eq. 21), leaving ÿ_d = −(Kp_m/m_m + Kp_s/m_s)·y_d −
  (Kv_m/m_m + Kv_s/m_s)·ẏ_d. Kp_i = m_i·k_p/2 and Kv_i = m_i·k_v/2 give ÿ_d + k_v·ẏ_d +
  k_p·y_d = 0, the sliding-mode controller's target (eq. 35): 210 N/m and 3.5 N·s/m per side.
  With the velocity filter (cut-off ω_v) in the loop the characteristic polynomial is
  s³ + ω_v·s² + (k_v·ω_v + k_p)·s + k_p·ω_v.
* Common mode. Then ẍ_m + ẍ_s = (C̄_m^f/m_m + C̄_s^f/m_s)·(f_h − f_e); C̄_i^f = m_i/(2·M_c)
  gives M_c·ÿ_c = f_h − f_e, the sliding-mode controller's target (eq. 36), i.e. the
  common-mode impedance Z_c = Z_m/C̄_m^f = 2·M_c·s of eq. 21–22: the operator feels the two
  shafts' own 70 g in free motion and Z_t = Z_c + Z_e in contact. For M_c = m (the default)
  C_i^f = −1/2: the force channels do not scale the operator's force, they cancel the
  coupling of the two modes — a force gain |C̄^f| > 1 would lighten the feel but amplify the
  observers' noise into the motors.
"""

from __future__ import annotations

from typing import Any

from ..model.builder import GraphBuilder
from ..model.graph import Graph, Op
from ..params import Params, four_channel_gains
from . import blocks

TITLE = "practical 4-channel bilateral controller (paper eqs. 16-21)"

#: The recursive states (poles near 1) get 32 bits, as in the sliding-mode controller. The
#: DAC scale constants get 25: this controller alone (without the plant) integrates — the
#: differential force is Δf = −(2·C^p + Q·m·s²·F)·y_d / (1 − Q), Q = g/(s+g) the observer,
#: F the velocity filter, and 1 − Q = s/(s+g) — so a relative error ε in LSB_f or 1/LSB_f
#: (1.7e-6 and 3.1e-6 at 18 bits) biases f̂ by ε·|f| and ramps the open-loop force by
#: ε·|f|·g·t: 15 DAC LSB after 2.8 s at 2 N (measured 19), 2 at 25 bits. In closed loop the
#: plant cancels the integrator (positions agree within 1 ADC LSB either way).
DESIGN_RULES: dict[str, Any] = {
    "nodes": {**{n: {"wl": 32} for n in ("v_m", "v_s", "z_m", "z_s")},
              "LSB_f": {"wl": 25}, "inv_LSB_f": {"wl": 25}}}


def build(p: Params) -> Graph:
    """The practical 4-channel controller as a :class:`Graph`."""
    k = four_channel_gains(p)
    b = GraphBuilder()
    blocks.adc_inputs(b, p.sensors.adc_bits)
    own = {
        "Kp_m": (k["Kp_m"], "master position gain, C_m^p = Kp_m + Kv_m·s (eqs. 16, 19, 21)"),
        "Kv_m": (k["Kv_m"], "master velocity gain (eqs. 16, 19, 21)"),
        "Kp_s": (k["Kp_s"], "slave position gain, C_s^p = Kp_s + Kv_s·s (eqs. 17, 19, 21)"),
        "Kv_s": (k["Kv_s"], "slave velocity gain (eqs. 17, 19, 21)"),
        "Cf_m": (k["Cf_m"], "master local force gain C_m^f (eq. 16)"),
        "Cb_m": (1.0 + k["Cf_m"], "C_2 = 1 + C_m^f (eqs. 16, 19)"),
        "Cf_s": (k["Cf_s"], "slave local force gain C_s^f (eq. 17)"),
        "Cb_s": (1.0 + k["Cf_s"], "C_3 = 1 + C_s^f (eqs. 17, 19)"),
    }
    blocks.add_constants(b, blocks.sensing_constants(p) | own | blocks.output_constants(p))
    blocks.sensing(b)

    b.group = "modes"
    b.op("y_d", Op.SUB, "x_m", "x_s", doc="x_m − x_s (eqs. 16–17)")
    b.op("dy_d", Op.SUB, "v_m", "v_s", doc="v_m − v_s")
    for i, side in (("m", "master"), ("s", "slave")):
        b.group = "position_control"
        b.op(f"fp_{i}", Op.MUL, f"Kp_{i}", "y_d", doc=f"Kp_{i}·(x_m − x_s)")
        b.op(f"fv_{i}", Op.MUL, f"Kv_{i}", "dy_d", doc=f"Kv_{i}·(v_m − v_s)")
        b.op(f"pd_{i}", Op.ADD, f"fp_{i}", f"fv_{i}", doc=f"C_{i}^p·(x_m − x_s), {side} PD")
        b.group = "force_control"
        h, e = (f"Cf_{i}", f"Cb_{i}") if i == "m" else (f"Cb_{i}", f"Cf_{i}")
        b.op(f"ch_{i}", Op.MUL, h, "fh_hat", doc=f"{side}: gain on f̂_h (eqs. 16–17, 19)")
        b.op(f"ce_{i}", Op.MUL, e, "fe_hat", doc=f"{side}: gain on f̂_e (eqs. 16–17, 19)")
        b.op(f"ff_{i}", Op.SUB, f"ch_{i}", f"ce_{i}", doc=f"{side} force channels")
    b.group = "force"
    b.op("f_m", Op.SUB, "ff_m", "pd_m", doc="f_m = −C_m^p·(x_m − x_s) + C_m^f·f̂_h − "
                                             "C̄_m^f·f̂_e (eq. 16)")
    b.op("f_s", Op.ADD, "pd_s", "ff_s", doc="f_s = C_s^p·(x_m − x_s) + C̄_s^f·f̂_h − "
                                            "C_s^f·f̂_e (eq. 17)")
    blocks.dac_outputs(b, p.sensors.dac_bits)
    return b.build(blocks.OUTPUTS, estimates=blocks.ESTIMATES, title=TITLE)
