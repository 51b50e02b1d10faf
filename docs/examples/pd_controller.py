"""A user's controller: bilateral PD position control (position-position teleoperation).

    e = x_m − x_s,   f_m = −(K·e + B·ė),   f_s = +(K·e + B·ė),   ė ≈ (e[k] − e[k−1])/Ts

Run the whole flow on it:

    fxp-bilateral flow --controller docs/examples/pd_controller.py:build --verify

The builder API: ``input`` (an ADC code), ``const`` (an exact real value, quantized by the
fixed-point design), ``op`` (add, sub, neg, mul, clamp), ``delay`` (a register: the value of
the previous period), ``output`` (a DAC code: rounded and saturated), and ``build(outputs)``.
``group`` names the design group of the nodes that follow ([types.groups] in a config).
"""

from fxp_bilateral.controllers import Graph, GraphBuilder, Op, Params

TITLE = "bilateral PD position controller (user example)"

#: word lengths a config without [types] gets (IWLs come from the float ranges)
DESIGN_RULES = {"default": {"wl": 24, "const_wl": 18}}

K = 150.0  #: coupling stiffness [N/m]: differential mode at 2·K/m = 8571 1/s² (93 rad/s)
B = 2.3  #: coupling damping [N·s/m]: ζ = B/(m·93 rad/s) ≈ 0.7 with m = 35 g


def build(p: Params) -> Graph:
    b = GraphBuilder()
    b.input("pos_m", p.sensors.adc_bits, "master position code")
    b.input("pos_s", p.sensors.adc_bits, "slave position code")
    b.const("lsb_x", p.LSB_x, "metres per ADC code")
    b.const("gain_k", K, "coupling stiffness K [N/m]")
    b.const("gain_b", B / p.controller.Ts, "B/Ts: damping over the difference quotient")
    b.const("limit", p.plant.f_max, "thrust limit [N]")
    b.const("per_newton", 1.0 / p.LSB_f, "DAC codes per newton")

    b.group = "error"
    b.op("dpos", Op.SUB, "pos_m", "pos_s", doc="x_m − x_s in ADC codes")
    b.op("err", Op.MUL, "lsb_x", "dpos", doc="e = x_m − x_s [m]")
    b.delay("err_prev", "err", prime=True, doc="e[k−1] (e[−1] = e[0])")
    b.op("derr", Op.SUB, "err", "err_prev", doc="e[k] − e[k−1]")
    b.group = "pd"
    b.op("spring", Op.MUL, "gain_k", "err", doc="K·e")
    b.op("damper", Op.MUL, "gain_b", "derr", doc="B·ė")
    b.op("coupling", Op.ADD, "spring", "damper", doc="K·e + B·ė")
    b.op("push_m", Op.NEG, "coupling", doc="f_m = −(K·e + B·ė)")
    b.group = "out"
    b.op("lim_m", Op.CLAMP, "push_m", "limit", doc="f_m within ±f_max")
    b.op("lim_s", Op.CLAMP, "coupling", "limit", doc="f_s within ±f_max")
    b.output("force_m", Op.MUL, "per_newton", "lim_m", bits=p.sensors.dac_bits,
             doc="master DAC code")
    b.output("force_s", Op.MUL, "per_newton", "lim_s", bits=p.sensors.dac_bits,
             doc="slave DAC code")
    return b.build(["force_m", "force_s"])
