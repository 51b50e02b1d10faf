"""The teleoperator around the controller, sampled at Ts: plant, hand, wall, DAC timing.

Plant (paper eqs. 10–11, 24): m_m·a_m = f_m + f_h, m_s·a_s = f_s − f_e, with the hand
f_h = −K_h·x_m − B_h·v_m + F_h and, in contact, the wall f_e = K_e·x_s + B_e·v_s + F_e
(positions measured from the rest point; F_h, F_e: external forces beyond the hand's spring
and the wall's, e.g. the wall's preload −K_e·x_w, or the two-port's port forces). The
spring-dampers act continuously (inside the continuous plant); the motor forces and F_h, F_e
are held over the period (zero-order hold), discretized exactly (matrix exponential). The
controller reads the ADC codes x/LSB_x at t_k (and, with ideal sensing, f_h and f_e at t_k);
its DAC codes give f = code·LSB_f, acting during [t_k, t_k+1), or one period later with one
period of computation delay. Rounding is left out (the linear model).

Everything is batched: K_h, B_h, K_e, B_e are arrays of one shape, and every matrix gets that
shape in front.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import UserError
from ..params import Params
from .linear import ControllerSS, Sensing

#: the closed loop's external inputs and recorded outputs
INPUTS = ("F_h", "F_e")
OUTPUTS = ("x_m", "v_m", "x_s", "v_s", "f_h", "f_e", "dac_code_m", "dac_code_s", "vbar_m", "vbar_s")
PLANT_STATES = ("x_m", "v_m", "x_s", "v_s")


@dataclass(frozen=True)
class ClosedLoop:
    """X[k+1] = A·X[k] + B·F[k],  Y[k] = C·X[k] + D·F[k]  (batched in front).

    X = plant (x_m, v_m, x_s, v_s at t_k), controller registers, [forces in flight];
    F = (F_h, F_e) held over the period; Y = :data:`OUTPUTS` at t_k, and the mean velocities
    over the period [t_k, t_k+1), v̄ = (x[k+1] − x[k])/Ts (the velocity whose product with a
    held force is the power delivered over the period)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    Ts: float


def _arr(*xs: float | np.ndarray) -> tuple[np.ndarray, ...]:
    return tuple(np.broadcast_arrays(*[np.asarray(x, dtype=np.float64) for x in xs]))


def plant_zoh(p: Params, K_h: float | np.ndarray, B_h: float | np.ndarray,
              K_e: float | np.ndarray, B_e: float | np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ): x[k+1] = Φ·x[k] + Γ·(f_m, f_s, F_h, F_e)[k], exact for held inputs."""
    kh, bh, ke, be = _arr(K_h, B_h, K_e, B_e)
    m_m, m_s = p.plant.m_m, p.plant.m_s
    M = np.zeros(kh.shape + (8, 8))
    M[..., 0, 1] = 1.0
    M[..., 1, 0], M[..., 1, 1] = -kh / m_m, -bh / m_m
    M[..., 2, 3] = 1.0
    M[..., 3, 2], M[..., 3, 3] = -ke / m_s, -be / m_s
    M[..., 1, 4] = M[..., 1, 6] = 1.0 / m_m  # f_m, F_h on the master
    M[..., 3, 5] = 1.0 / m_s  # f_s on the slave
    M[..., 3, 7] = -1.0 / m_s  # F_e against it
    E = scipy.linalg.expm(M * p.controller.Ts)
    return E[..., :4, :4], E[..., :4, 4:]


def closed_loop(p: Params, ctrl: ControllerSS, K_h: float | np.ndarray,
                B_h: float | np.ndarray, K_e: float | np.ndarray = 0.0,
                B_e: float | np.ndarray = 0.0, delay_steps: int | None = None) -> ClosedLoop:
    """The sampled closed loop (module doc); ``delay_steps`` None: the config's."""
    delay = p.controller.delay_steps if delay_steps is None else delay_steps
    if delay not in (0, 1):
        raise ValueError("delay_steps must be 0 or 1")
    n_codes = len(ctrl.inputs) - (2 if ctrl.sensing is Sensing.IDEAL else 0)
    if n_codes != 2 or len(ctrl.outputs) != 2:
        raise UserError(f"the teleoperator loop needs a controller with 2 ADC inputs (master, "
                        f"slave) and 2 DAC outputs; this one has {n_codes} and "
                        f"{len(ctrl.outputs)}")
    kh, bh, ke, be = _arr(K_h, B_h, K_e, B_e)
    shape = kh.shape
    Phi, Gam = plant_zoh(p, kh, bh, ke, be)
    Gf, GF = Gam[..., :2], Gam[..., 2:]
    nc = ctrl.n
    n_in = len(ctrl.inputs)
    # controller inputs u = Sp·x_p + SF·F: the ADC codes, then the true forces (ideal)
    Sp = np.zeros(shape + (n_in, 4))
    SF = np.zeros(shape + (n_in, 2))
    Sp[..., 0, 0] = Sp[..., 1, 2] = 1.0 / p.LSB_x
    if ctrl.sensing is Sensing.IDEAL:
        Sp[..., 2, 0], Sp[..., 2, 1], SF[..., 2, 0] = -kh, -bh, 1.0
        Sp[..., 3, 2], Sp[..., 3, 3], SF[..., 3, 1] = ke, be, 1.0
    # forces the DAC codes represent: f = LSB_f·(C·x_c + D·u)
    Fc = p.LSB_f * np.broadcast_to(ctrl.C, shape + ctrl.C.shape)
    Fp = p.LSB_f * ctrl.D @ Sp
    FF = p.LSB_f * ctrl.D @ SF
    Bc = np.broadcast_to(ctrl.B, shape + ctrl.B.shape)
    Ac = np.broadcast_to(ctrl.A, shape + ctrl.A.shape)
    nd = 2 * delay
    n = 4 + nc + nd
    A = np.zeros(shape + (n, n))
    B = np.zeros(shape + (n, 2))
    pc = slice(4, 4 + nc)
    A[..., pc, :4] = Bc @ Sp
    A[..., pc, pc] = Ac
    B[..., pc, :] = Bc @ SF
    if delay == 0:
        A[..., :4, :4] = Phi + Gf @ Fp
        A[..., :4, pc] = Gf @ Fc
        B[..., :4, :] = GF + Gf @ FF
    else:
        pd = slice(4 + nc, n)
        A[..., :4, :4] = Phi
        A[..., :4, pd] = Gf
        B[..., :4, :] = GF
        A[..., pd, :4] = Fp
        A[..., pd, pc] = Fc
        B[..., pd, :] = FF
    # outputs at t_k
    C = np.zeros(shape + (len(OUTPUTS), n))
    D = np.zeros(shape + (len(OUTPUTS), 2))
    for i in range(4):
        C[..., i, i] = 1.0
    C[..., 4, 0], C[..., 4, 1], D[..., 4, 0] = -kh, -bh, 1.0
    C[..., 5, 2], C[..., 5, 3], D[..., 5, 1] = ke, be, 1.0
    C[..., 6:8, :4] = Fp / p.LSB_f
    C[..., 6:8, pc] = Fc / p.LSB_f
    D[..., 6:8, :] = FF / p.LSB_f
    # mean velocities over the period, (x[k+1] − x[k])/Ts: power-conjugate to held forces
    for row, i in ((8, 0), (9, 2)):
        C[..., row, :] = A[..., i, :] / p.controller.Ts
        C[..., row, i] -= 1.0 / p.controller.Ts
        D[..., row, :] = B[..., i, :] / p.controller.Ts
    states = PLANT_STATES + ctrl.states + (("f_m_next", "f_s_next") if delay else ())
    return ClosedLoop(A, B, C, D, states, p.controller.Ts)


def simulate_linear(cl: ClosedLoop, F: np.ndarray) -> np.ndarray:
    """Step the (unbatched) closed loop from rest: F (N, 2) → Y (N, len(OUTPUTS))."""
    X = np.zeros(cl.A.shape[-1])
    Y = np.empty((len(F), len(OUTPUTS)))
    for k in range(len(F)):
        Y[k] = cl.C @ X + cl.D @ F[k]
        X = cl.A @ X + cl.B @ F[k]
    return Y
