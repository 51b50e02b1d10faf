"""A user's switching controller for a 3-DoF device (docs/examples/dof3.toml): per axis a PD
coupling on filtered velocities, a friction compensation read from one measured friction curve
by both motors, a dead zone and a contact flag with hysteresis, the forces limited by min/max.

    e = x_m − x_s,   v̂ = v̂[k−1] + a·((x − x[k−1])/Ts − v̂[k−1])   (first-order filter, τ = 1 ms)
    f = K·e + B·(v̂_m − v̂_s), 0 in the dead zone |e| < e_dead
    contact = f > f_on  or  (contact[k−1] and f > f_off)              (hysteresis)
    F_m = min(max(−f + F̂(v̂_m), −f_max), f_max)
    F_s = min(max(f + (0 in contact, else F̂(v̂_s)), −f_max), f_max)

F̂ is a 17-point table of F_c·tanh(v/v_0) on breakpoints dense around v = 0 (a measured curve
has uneven breakpoints): one table, two readers (``lut(…, table="fr_m")``), one ROM.

    fxp-bilateral optimize --config docs/examples/dof3.toml --tolerance figures=0.1,beyond=0.01,adc=20,dac=8 --out d.toml
    fxp-bilateral simulate --config docs/examples/dof3.toml --engine fixed
"""

import math

from fxp_bilateral.controllers import Graph, GraphBuilder, Op, Params

TITLE = "3-DoF switching PD with a shared friction table (user example)"

DESIGN_RULES = {"default": {"wl": 24, "const_wl": 18}}

K = 150.0  #: coupling stiffness [N/m]
B = 2.3  #: coupling damping [N·s/m]
TAU = 1e-3  #: velocity filter time constant [s]
F_C = 0.1  #: the friction the compensation assumes, every axis [N]
V_0 = 0.004  #: the friction curve's velocity scale [m/s]
E_DEAD = 20e-6  #: dead zone of the position error [m]
F_ON, F_OFF = 0.3, 0.15  #: contact begins above F_ON, ends at F_OFF [N]
#: the friction curve's breakpoints [m/s]: dense around 0, where it bends
V_POINTS = (-0.2, -0.1, -0.05, -0.02, -0.01, -0.005, -0.0025, -0.001, 0.0,
            0.001, 0.0025, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)


def _velocity(b: GraphBuilder, i: str) -> str:
    """x_i [m] and its filtered velocity v̂_i [m/s]."""
    b.op(f"x_{i}", Op.MUL, "lsb_x", f"pos_{i}", doc=f"x_{i} [m]")
    b.delay(f"x_{i}_prev", f"x_{i}", prime=True, doc=f"x_{i}[k−1]")
    b.op(f"dx_{i}", Op.SUB, f"x_{i}", f"x_{i}_prev", doc="the step's displacement")
    b.op(f"vr_{i}", Op.MUL, "inv_ts", f"dx_{i}", doc="difference quotient [m/s]")
    b.delay(f"vf_{i}_prev", f"vf_{i}", doc="v̂[k−1]")
    b.op(f"ev_{i}", Op.SUB, f"vr_{i}", f"vf_{i}_prev", doc="innovation")
    b.op(f"dv_{i}", Op.MUL, "alpha", f"ev_{i}", doc="a·innovation")
    return b.op(f"vf_{i}", Op.ADD, f"vf_{i}_prev", f"dv_{i}", doc=f"v̂_{i} [m/s]")


def build(p: Params) -> Graph:
    b = GraphBuilder()
    Ts = p.controller.Ts
    b.input("pos_m", p.sensors.adc_bits, "master position code")
    b.input("pos_s", p.sensors.adc_bits, "slave position code")
    for name, value, doc in (
            ("lsb_x", p.LSB_x, "metres per ADC code"), ("inv_ts", 1.0 / Ts, "1/Ts"),
            ("alpha", Ts / (TAU + Ts), "filter gain a = Ts/(τ + Ts)"),
            ("gain_k", K, "K [N/m]"), ("gain_b", B, "B [N·s/m]"),
            ("e_dead", E_DEAD, "dead zone [m]"), ("zero", 0.0, "0"),
            ("f_on", F_ON, "contact on [N]"), ("f_off", F_OFF, "contact off [N]"),
            ("f_lim", p.plant.f_max, "thrust limit [N]"), ("f_neg", -p.plant.f_max, "−f_max"),
            ("per_newton", 1.0 / p.LSB_f, "DAC codes per newton")):
        b.const(name, value, doc)
    b.group = "velocity"
    vm, vs = _velocity(b, "m"), _velocity(b, "s")
    b.group = "pd"
    b.op("dpos", Op.SUB, "x_m", "x_s", doc="e = x_m − x_s [m]")
    b.op("dvel", Op.SUB, vm, vs, doc="v̂_m − v̂_s")
    b.op("spring", Op.MUL, "gain_k", "dpos", doc="K·e")
    b.op("damper", Op.MUL, "gain_b", "dvel", doc="B·ė")
    b.op("pd", Op.ADD, "spring", "damper", doc="K·e + B·ė")
    b.op("abs_e", Op.ABS, "dpos", doc="|e|")
    b.op("dead", Op.LT, "abs_e", "e_dead", doc="in the dead zone")
    b.op("f", Op.SELECT, "dead", "zero", "pd", doc="the coupling force, 0 in the dead zone")
    b.group = "contact"
    b.op("press", Op.GT, "f", "f_on", doc="pressed beyond f_on")
    b.op("held", Op.GT, "f", "f_off", doc="still beyond f_off")
    b.delay("contact_prev", "contact", doc="contact[k−1]")
    b.op("kept", Op.AND, "contact_prev", "held", doc="in contact and still pressed")
    b.op("contact", Op.OR, "press", "kept", doc="contact, with hysteresis")
    b.group = "friction"
    curve = [F_C * math.tanh(v / V_0) for v in V_POINTS]
    b.lut("fr_m", vm, curve, breakpoints=V_POINTS, doc="F̂(v̂_m): the master's friction")
    b.lut("fr_s", vs, table="fr_m", doc="F̂(v̂_s): the slave's, the same table")
    b.op("comp_s", Op.SELECT, "contact", "zero", "fr_s", doc="off in contact")
    b.group = "out"
    b.op("nf", Op.NEG, "f", doc="−f")
    b.op("u_m", Op.ADD, "nf", "fr_m", doc="master force before the limit")
    b.op("u_s", Op.ADD, "f", "comp_s", doc="slave force before the limit")
    for i in ("m", "s"):
        b.op(f"hi_{i}", Op.MAX, f"u_{i}", "f_neg", doc="no less than −f_max")
        b.op(f"lim_{i}", Op.MIN, f"hi_{i}", "f_lim", doc="no more than f_max")
        b.output(f"force_{i}", Op.MUL, "per_newton", f"lim_{i}", bits=p.sensors.dac_bits,
                 doc=f"{'master' if i == 'm' else 'slave'} DAC code")
    return b.build(["force_m", "force_s"], title=TITLE)
