"""Building blocks the built-in controllers share: position from the ADC code, the velocity
filter, the reaction-force observer (paper eq. 54) and the saturated DAC output.

Each block appends its nodes to a :class:`~fxp_bilateral.model.graph.GraphBuilder` under the
side's suffix ``i`` ("m" master, "s" slave), in evaluation order. The first-order filters are
written in delta form, y += c·(u − y), so their DC gain stays exactly 1 when c is quantized:

    v[k] = α·v[k−1] + (1−α)/Ts·(x[k] − x[k−1])  ⇔  v += c_v·((x − x_prev)/Ts − v),  c_v = 1−α
    z[k] = β·z[k−1] + (1−β)·(f[k−1] + g·m·v)    ⇔  z += c_z·(f_prev + g·m·v − z),   c_z = 1−β
"""

from __future__ import annotations

import math

from ..model.builder import GraphBuilder
from ..model.graph import Op
from ..params import Params

SIDES = ("m", "s")
SIDE_NAME = {"m": "master", "s": "slave"}


def sensing_constants(p: Params) -> dict[str, tuple[float, str]]:
    """Constants of the sensing blocks: name → (exact value, doc)."""
    c = p.controller
    return {
        "LSB_x": (p.LSB_x, "ADC resolution [m] (step 1)"),
        "inv_Ts": (1.0 / c.Ts, "1/Ts (step 2: velocity filter)"),
        "c_v": (-math.expm1(-c.omega_v * c.Ts), "1−α, α = exp(−ω_v·Ts) (step 2, delta form)"),
        "gm_m": (c.g * p.m_m_nom, "g·m_m (step 3, eq. 54)"),
        "gm_s": (c.g * p.m_s_nom, "g·m_s (step 3, eq. 54)"),
        "c_z": (-math.expm1(-c.g * c.Ts), "1−β, β = exp(−g·Ts) (step 3, delta form)"),
    }


def output_constants(p: Params) -> dict[str, tuple[float, str]]:
    """Constants of the output block: thrust limit and DAC scaling."""
    return {
        "f_max": (p.plant.f_max, "thrust limit (step 9)"),
        "inv_LSB_f": (1.0 / p.LSB_f, "1/LSB_f (step 9)"),
        "LSB_f": (p.LSB_f, "DAC resolution [N] (step 9)"),
    }


def add_constants(b: GraphBuilder, table: dict[str, tuple[float, str]]) -> None:
    for name, (value, doc) in table.items():
        b.const(name, value, doc)


def position_and_velocity(b: GraphBuilder, i: str) -> None:
    """x_i = LSB_x·code_i; v_i: the filtered difference, x[−1] = x[0] (no start-up kick)."""
    side = SIDE_NAME[i]
    b.group = "position"
    b.op(f"x_{i}", Op.MUL, "LSB_x", f"code_{i}", doc=f"{side} position (step 1)")
    b.delay(f"x_{i}_prev", f"x_{i}", prime=True,
            doc="x[k−1]; x[−1] = x[0] (step 2: velocity filter)")
    b.op(f"dx_{i}", Op.SUB, f"x_{i}", f"x_{i}_prev", doc="x[k] − x[k−1] (step 2: velocity filter)")
    b.group = "velocity"
    b.op(f"r_{i}", Op.MUL, "inv_Ts", f"dx_{i}", doc="raw velocity (x[k]−x[k−1])/Ts")
    b.delay(f"v_{i}_prev", f"v_{i}", doc="v[k−1]")
    b.op(f"ev_{i}", Op.SUB, f"r_{i}", f"v_{i}_prev", doc="velocity filter error")
    b.op(f"dv_{i}", Op.MUL, "c_v", f"ev_{i}", doc="(1−α)·(r − v[k−1])")
    b.op(f"v_{i}", Op.ADD, f"v_{i}_prev", f"dv_{i}",
         doc=f"{side} velocity (step 2: velocity filter)")


def observer(b: GraphBuilder, i: str) -> None:
    """Reaction-force observer (eq. 54): z = low-pass of f[k−1] + g·m·v; then
    f̂_h = g·m_m·v_m − z_m on the master, f̂_e = z_s − g·m_s·v_s on the slave."""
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


def sensing(b: GraphBuilder) -> None:
    """Both sides: position, velocity and observer, master first."""
    for i in SIDES:
        position_and_velocity(b, i)
        observer(b, i)


def dac_outputs(b: GraphBuilder, dac_bits: int, force: str = "f") -> None:
    """``<force>_i`` saturated to ±f_max, DAC code = round(f/LSB_f) (saturated to the code
    range), and the force the code represents (the observers' f[k−1])."""
    for i in SIDES:
        b.group = "force"
        b.op(f"fc_{i}", Op.CLAMP, f"{force}_{i}", "f_max", doc="saturate to ±f_max (step 9)")
        b.output(f"dac_{i}", Op.MUL, "inv_LSB_f", f"fc_{i}", bits=dac_bits,
                 doc="DAC code = round(f/LSB_f), saturated (step 9)")
        b.op(f"fq_{i}", Op.MUL, "LSB_f", f"dac_{i}", doc="force the DAC code represents")


def adc_inputs(b: GraphBuilder, adc_bits: int) -> None:
    b.input("code_m", adc_bits, "ADC code of the master position")
    b.input("code_s", adc_bits, "ADC code of the slave position")


#: the teleoperator's force estimates, for analyses that compare them with ideal sensing
ESTIMATES = (("fh_hat", "f_h"), ("fe_hat", "f_e"))
#: the outputs every built-in controller drives: master then slave DAC code
OUTPUTS = ("dac_m", "dac_s")
