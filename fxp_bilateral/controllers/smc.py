"""The paper's controller: chattering-free sliding-mode control in the virtual modes of the
Hadamard matrix (paper eqs. 25–30, 35–36, 48, 50–54), with reaction-force observers.

Built from the parameters of ``[controller]`` (D, k_p, k_v, M_c, g, omega_v, Ts, the model
masses). The steps cited in the node docs are those of the reference's controller section.
"""

from __future__ import annotations

from typing import Any

from ..fixedpoint.tables import default_rules_table, default_types_table
from ..model.builder import GraphBuilder
from ..model.graph import Graph, Op
from ..params import Params
from . import blocks

TITLE = "robust bilateral control, sliding-mode controller (paper eqs. 50-54)"

#: the default design rules (the [types] table a config without one gets): the seed file
DESIGN_RULES: dict[str, Any] = default_rules_table()
#: the committed default design (derived from the rules by range analysis; see regenerate)
DEFAULT_DESIGN: dict[str, Any] = default_types_table()


def smc_constants(p: Params) -> dict[str, tuple[float, str]]:
    c = p.controller
    return {
        "inv_M_c": (1.0 / c.M_c, "1/M_c (step 5, eqs. 35–36, 48)"),
        "k_v": (c.k_v, "velocity gain (step 5, eq. 35)"),
        "k_p": (c.k_p, "position gain (step 5, eq. 35)"),
        "Ts": (c.Ts, "control period (step 6, eqs. 50–51)"),
        "D": (c.D, "SMC robustness gain (eqs. 50–51)"),
        "hm_m": (p.m_m_nom / 2.0, "m_m/2 (eq. 52)"),
        "hm_s": (p.m_s_nom / 2.0, "m_s/2 (eq. 52)"),
    }


def build(p: Params) -> Graph:
    """The controller as a :class:`Graph` (evaluation order, documented names)."""
    b = GraphBuilder()
    smc_forces(b, p)
    blocks.dac_outputs(b, p.sensors.dac_bits)
    return b.build(blocks.OUTPUTS, estimates=blocks.ESTIMATES, title=TITLE)


def smc_forces(b: GraphBuilder, p: Params) -> None:
    """Inputs, constants, sensing and the sliding-mode control law up to the motor forces
    f_m, f_s (eq. 52), before their saturation and the DAC."""
    smc_sensing(b, p)
    smc_law(b)


def smc_sensing(b: GraphBuilder, p: Params) -> None:
    """The ADC inputs, the constants, and the sensing blocks (steps 1–3)."""
    blocks.adc_inputs(b, p.sensors.adc_bits)
    blocks.add_constants(b, blocks.sensing_constants(p) | smc_constants(p)
                         | blocks.output_constants(p))
    blocks.sensing(b)


def smc_law(b: GraphBuilder, fh: str = "fh_hat", fe: str = "fe_hat") -> None:
    """Steps 4–8 on the force estimates ``fh``, ``fe``: modes, equivalent controls,
    integrators, the sliding-mode law and the motor forces f_m, f_s (eqs. 50–52)."""

    b.group = "modes"
    b.op("y_d", Op.SUB, "x_m", "x_s", doc="differential position (step 4, eqs. 25–30)")
    b.op("dy_c", Op.ADD, "v_m", "v_s", doc="common velocity (step 4, eqs. 25–30)")
    b.op("dy_d", Op.SUB, "v_m", "v_s", doc="differential velocity (step 4, eqs. 25–30)")
    b.group = "ueq"
    b.op("df_hat", Op.SUB, fh, fe, doc="f̂_h − f̂_e (step 5, eqs. 35–36, 48)")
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
