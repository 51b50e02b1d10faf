"""The planar2 arm linearized at a pose, one joint at a time, for the linear analysis.

Each joint is analyzed as a linear axis (its arc x_k = l_k·(q_k − q_k0), its force τ_k/l_k):
its mass the arm's inertia on that joint with the other joint held, M_kk(q)/l_k² (motor
included); the hand's and the walls' Cartesian stiffness K and damping B seen by that joint,
(Jᵀ·K·J)_kk/l_k². The joints' coupling (M_12 and the Jacobian's off-diagonal terms) is left
out here: the disturbance observers are what absorb it, and the closed-loop simulation, which
keeps it, shows how well. The pose of a scenario is its operating point: the float reference
at the end of the scenario's longest hold (master and slave each at their own joint angles).
The arm's kinematics and inertia are read from the engine's own functions
(:mod:`fxp_bilateral.engines.vm`), so the analysis cannot model a different arm.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..engines import physics
from ..engines.sim import plant_row
from ..params import Arm, Params, Scenario


def _row(p: Params, arm: Arm) -> np.ndarray:
    """A one-row plant array with the arm's geometry (physics.Pl columns)."""
    return plant_row(p, p.scenarios[0], arm)[None, :]


def jacobian(p: Params, arm: Arm, q: tuple[float, float]) -> np.ndarray:
    """J = ∂(x, y)/∂(q1, q2) at q."""
    _, _, j11, j12, j21, j22 = physics._arm_kin(_row(p, arm), 0, q[0], q[1])
    return np.array([[j11, j12], [j21, j22]])


def mass_matrix(p: Params, arm: Arm, q2: float, motors: tuple[float, float]) -> np.ndarray:
    """M(q) [kg·m²], from the engine's joint accelerations: column j of M⁻¹ is the
    acceleration at rest under a unit torque on joint j."""
    P = _row(p, arm)
    inv = np.array([physics._arm_accel(P, 0, motors[0], motors[1], q2, 0.0, 0.0, *u)
                    for u in ((1.0, 0.0), (0.0, 1.0))]).T
    return np.asarray(np.linalg.inv(inv))


@dataclass(frozen=True)
class Pose:
    """A scenario's operating pose and what joint k sees there."""

    scenario: str
    t_s: float
    q_m: tuple[float, float]  #: master joint angles [rad]
    q_s: tuple[float, float]  #: slave joint angles [rad]
    m_m: float  #: master mass on joint k, M_kk/l_k² [kg]
    m_s: float  #: slave mass on joint k [kg]
    coupling: float  #: |M_12|/√(M_11·M_22) of the slave arm (0: decoupled)
    K_h: float
    B_h: float
    K_e: float
    B_e: float

    def to_json(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "t_s": round(self.t_s, 12),  # (k + 1)·Ts
                "q_m_rad": [round(x, 9) for x in self.q_m],
                "q_s_rad": [round(x, 9) for x in self.q_s],
                "m_m_kg": round(self.m_m, 9), "m_s_kg": round(self.m_s, 9),
                "coupling": round(self.coupling, 6), "K_h": round(self.K_h, 6),
                "B_h": round(self.B_h, 6), "K_e": round(self.K_e, 6),
                "B_e": round(self.B_e, 6)}


def joint_pose(p: Params, k: int, sc: Scenario, t_s: float, x_m: tuple[float, float],
               x_s: tuple[float, float]) -> Pose:
    """Joint k's linear stand-in at the pose of the joint arcs x_m, x_s (both joints)."""
    arm = p.axes.arm
    ls = (arm.l1, arm.l2)
    q0 = (arm.q1, arm.q2)
    q_m = (q0[0] + x_m[0] / ls[0], q0[1] + x_m[1] / ls[1])
    q_s = (q0[0] + x_s[0] / ls[0], q0[1] + x_s[1] / ls[1])
    a0, a1 = p.axis(0), p.axis(1)
    M_m = mass_matrix(p, arm, q_m[1], (a0.plant.m_m, a1.plant.m_m))
    M_s = mass_matrix(p, arm, q_s[1], (a0.plant.m_s, a1.plant.m_s))
    s0, s1 = sc.axis(0), sc.axis(1)
    J_m, J_s = jacobian(p, arm, q_m), jacobian(p, arm, q_s)
    ll = ls[k] ** 2

    def seen(J: np.ndarray, d: tuple[float, float]) -> float:
        return float((J.T @ np.diag(d) @ J)[k, k] / ll)

    walls = tuple(1.0 if s.x_w is not None else 0.0 for s in (s0, s1))
    return Pose(sc.name, t_s, q_m, q_s, float(M_m[k, k] / ll), float(M_s[k, k] / ll),
                float(abs(M_s[0, 1]) / np.sqrt(M_s[0, 0] * M_s[1, 1])),
                seen(J_m, (s0.K_h, s1.K_h)), seen(J_m, (s0.B_h, s1.B_h)),
                seen(J_s, (s0.K_e * walls[0], s1.K_e * walls[1])),
                seen(J_s, (s0.B_e * walls[0], s1.B_e * walls[1])))


def stand_in(p: Params, k: int, pose: Pose, sc: Scenario) -> tuple[Params, Scenario]:
    """The single-axis parameters and scenario of joint k at the pose: its masses, the
    hand and the wall it sees (a wall on any Cartesian axis is a contact of the joint;
    the linear model does not read the wall's position)."""
    one = p.axis(k)
    one = replace(one, plant=replace(one.plant, m_m=pose.m_m, m_s=pose.m_s),
                  controller=replace(one.controller, m_m_nom=p.m_m_nom, m_s_nom=p.m_s_nom))
    contact = sc.axis(0).x_w is not None or sc.axis(1).x_w is not None
    s = replace(sc.axis(k), K_h=pose.K_h, B_h=pose.B_h, K_e=pose.K_e, B_e=pose.B_e,
                x_w=0.0 if contact else None)
    return one, s
