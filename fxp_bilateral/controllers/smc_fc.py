"""The paper's sliding-mode controller (``smc``) with friction compensation and a contact
schedule: a controller for motors with Coulomb friction (``[plant] f_coulomb``), built with
every kind of nonlinear cell — comparisons, Booleans and a Boolean register, select, abs,
min/max and a look-up table — each for a physical reason (``[smc_fc]`` sets the values):

* **friction compensation** on each motor, F̂_c·sign(v̂): the observers (eq. 54) see
  friction as an external force, so without it the operator feels both motors' friction
  (f_h − f_e = 2·F_c·sign(v) in free motion). It acts on the filtered velocity v̂ (step 2):
  off in a dead zone |v̂| < v_dead, where v̂ is ADC noise and a sign would chatter; beyond it
  ramped from 0 to F_c over v_ramp (min of the ramp and F_c: no force step at the edge), with
  the sign of v̂ (select);
* **contact detection** on the estimated environment force f̂_e, clipped at 0 (max: a wall
  only pushes; a negative estimate is noise), with hysteresis: contact begins above f_on and
  ends at f_off (or, and, not, and a register of the contact Boolean);
* **a contact schedule**: in contact, a common-mode damping b(f̂_e)·ẏ_c split over both
  motors, b from a table over 0 … f_top rising from 0 to b_max (1 − e^(−3·f/f_top) shape):
  more damping the harder the wall is pressed, for the impact and the force steps.

The compensation acts twice, as in a reaction-force observer with a friction model: its
force joins f_m and f_s of eq. 52 before the saturation and the DAC (so the motors overcome
the friction), and the observers' disturbance estimates, which see friction as an external
force, get the modelled friction back (f̂_h + F̂_c·sign(v̂_m), f̂_e − F̂_c·sign(v̂_s)) before
the sliding-mode law reads them: else its integrators (eqs. 50–51) would cancel the
compensation as one more disturbance.
"""

from __future__ import annotations

import math
from typing import Any

from ..fixedpoint.tables import default_rules_table, merge_types
from ..model.builder import GraphBuilder
from ..model.graph import Graph, Op
from ..params import Params
from . import blocks
from .smc import smc_law, smc_sensing

TITLE = ("sliding-mode controller with friction compensation and a contact schedule "
         "(paper eqs. 50-54)")

#: the sliding-mode controller's design rules (32-bit states), and 32 bits for the friction
#: compensation: with Coulomb friction in the plant one DAC LSB of force decides whether a
#: motor sticks or slides, so the closed loop magnifies the compensation's rounding (25 bits:
#: 8 ADC LSB from the float reference on the hard wall, 32 bits: 1; measured)
DESIGN_RULES: dict[str, Any] = merge_types(default_rules_table(),
                                           {"groups": {"friction": {"wl": 32}}})

#: points of the damping schedule's table
SCHEDULE_POINTS = 9


def schedule(p: Params) -> list[float]:
    """The contact damping table b(f̂_e) on 0 … f_top [N·s/m]."""
    fc = p.friction_comp
    shape = [(1.0 - math.exp(-3.0 * k / (SCHEDULE_POINTS - 1))) / (1.0 - math.exp(-3.0))
             for k in range(SCHEDULE_POINTS)]
    return [fc.b_max * s for s in shape]


def build(p: Params) -> Graph:
    """The controller as a :class:`Graph`."""
    fc = p.friction_comp
    F_c = p.plant.f_coulomb if fc.F_c is None else fc.F_c
    b = GraphBuilder()
    smc_sensing(b, p)
    for name, value, doc in (
            ("k_zero", 0.0, "0 (the dead zone's and the free motion's output)"),
            ("F_c", F_c, "compensated Coulomb force per motor [N]"),
            ("v_dead", fc.v_dead, "dead zone of the compensation [m/s]"),
            ("k_fc", F_c / fc.v_ramp, "the compensation's ramp F_c/v_ramp [N·s/m]"),
            ("f_on", fc.f_on, "contact detected above [N]"),
            ("f_off", fc.f_off, "contact released at [N]"),
            ("mhalf", -0.5, "−1/2: the common-mode damping split over both motors")):
        b.const(name, value, doc)
    for i in blocks.SIDES:
        side = blocks.SIDE_NAME[i]
        b.group = "friction"
        b.op(f"av_{i}", Op.ABS, f"v_{i}", doc=f"|v̂| of the {side}")
        b.op(f"still_{i}", Op.LT, f"av_{i}", "v_dead", doc="in the dead zone")
        b.op(f"ex_{i}", Op.SUB, f"av_{i}", "v_dead", doc="|v̂| beyond the dead zone")
        b.op(f"rp_{i}", Op.MUL, "k_fc", f"ex_{i}", doc="the ramp")
        b.op(f"mag_{i}", Op.MIN, f"rp_{i}", "F_c", doc="the ramp, at most F_c")
        b.op(f"fw_{i}", Op.GE, f"v_{i}", "k_zero", doc="moving forward (v̂ ≥ 0)")
        b.op(f"nmag_{i}", Op.NEG, f"mag_{i}")
        b.op(f"sg_{i}", Op.SELECT, f"fw_{i}", f"mag_{i}", f"nmag_{i}",
             doc="F̂_c·sign(v̂), ramped")
        b.op(f"fcomp_{i}", Op.SELECT, f"still_{i}", "k_zero", f"sg_{i}",
             doc=f"friction compensation of the {side} (0 in the dead zone)")
    b.group = "observer"
    b.op("fh_cor", Op.ADD, "fh_hat", "fcomp_m",
         doc="the operator's force: the observer's estimate with the friction model back")
    b.op("fe_cor", Op.SUB, "fe_hat", "fcomp_s",
         doc="the environment's force: the observer's estimate with the friction model back")
    b.group = "contact"
    b.op("fe_c", Op.MAX, "fe_cor", "k_zero", doc="f̂_e ≥ 0: a wall only pushes")
    b.op("c_on", Op.GT, "fe_c", "f_on", doc="contact begins")
    b.op("c_rel", Op.LE, "fe_c", "f_off", doc="contact ends")
    b.delay("c_prev", "in_contact", doc="contact in the previous period")
    b.op("c_hold", Op.AND, "c_prev", "c_kept", doc="in contact and not released")
    b.op("c_kept", Op.NOT, "c_rel", doc="not released")
    b.op("in_contact", Op.OR, "c_on", "c_hold", doc="in contact (with hysteresis)")
    b.lut("b_c", "fe_c", schedule(p), 0.0, fc.f_top,
          doc="the contact's common-mode damping b(f̂_e) [N·s/m]")
    b.op("d_c", Op.MUL, "b_c", "dy_c", doc="b·ẏ_c, the common-mode damping force")
    b.op("dh_c", Op.MUL, "mhalf", "d_c", doc="−b·ẏ_c/2 on each motor")
    b.op("fd_c", Op.SELECT, "in_contact", "dh_c", "k_zero", doc="damping in contact only")
    smc_law(b, "fh_cor", "fe_cor")
    for i in blocks.SIDES:
        b.group = "force"
        b.op(f"fa_{i}", Op.ADD, f"f_{i}", f"fcomp_{i}", doc="eq. 52 plus the compensation")
        b.op(f"ft_{i}", Op.ADD, f"fa_{i}", "fd_c", doc="…plus the contact damping")
    blocks.dac_outputs(b, p.sensors.dac_bits, force="ft")
    return b.build(blocks.OUTPUTS, estimates=(("fh_cor", "f_h"), ("fe_cor", "f_e")),
                   title=TITLE)
