"""Transparency and passivity of the sampled teleoperator as a two-port (paper §2.2).

The two-port is the master, the controller and the slave, with neither hand nor wall: port
forces f_h (operator, on the master) and f_e (environment, against the slave), held over the
period, and port velocities v_m, v_s their power conjugates, the mean velocities over the
period (x[k+1] − x[k])/Ts: the energy a port takes in over a period is then f·v·Ts exactly,
so that passivity is judged on energy (a bare mass is lossless, h11 = (2m/Ts)·j·tan(ωTs/2),
where the velocity at t_k would show a spurious Re h11 ≈ −m·ω²·Ts/2). The frequency response
at z = e^{jωTs} gives the admittance Y, v = Y·(f_h, f_e), and from it the hybrid matrix of
eq. 12,

    [f_h; −v_s] = h·[v_m; f_e]:  h11 = 1/Y11, h12 = −Y12/Y11, h21 = −Y21/Y11,
                                 h22 = −det(Y)/Y11,

the transmitted impedance of eq. 14 for a wall Z_e(jω) = K_e/(jω) + B_e,

    Z_t = h11 − h12·h21/(Z_e^{-1} + h22),

and Llewellyn's absolute-stability figures of eq. 15, Re{h11} ≥ 0 and

    η(ω) = −Re{h12·h21}/|h12·h21| + 2·Re{h11}·Re{h22}/|h12·h21| ≥ 1.

The ideal (eq. 13) is h = [[0, 1], [−1, 0]]; the practical 4-channel teleoperator gives
eq. 23, h = [[Z_c, 1], [−1, 0]] and Z_t = Z_c + Z_e (eq. 22). For this controller the common
mode obeys M_c·ÿ_c = f_h − f_e (eq. 36) with y_c = x_m + x_s, so Z_c(jω) = 2·M_c·jω.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import Params
from .linear import ControllerSS
from .plant import OUTPUTS, closed_loop


def freq_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                  omega: np.ndarray, Ts: float) -> np.ndarray:
    """C·(zI − A)⁻¹·B + D at z = e^{jωTs}: (len(omega), n_out, n_in)."""
    z = np.exp(1j * np.asarray(omega) * Ts)
    n = A.shape[-1]
    M = z[:, None, None] * np.eye(n) - A
    X = np.linalg.solve(M, np.broadcast_to(B, (len(z),) + B.shape).astype(complex))
    return C @ X + D


@dataclass(frozen=True)
class TwoPort:
    """h(jω) of the sampled teleoperator on a frequency grid (module doc)."""

    omega: np.ndarray  #: [rad/s]
    h11: np.ndarray
    h12: np.ndarray
    h21: np.ndarray
    h22: np.ndarray

    @property
    def freq_hz(self) -> np.ndarray:
        return self.omega / (2 * np.pi)

    def Z_t(self, K_e: float, B_e: float) -> np.ndarray:
        """Transmitted impedance with the wall Z_e = K_e/(jω) + B_e (eq. 14, multiplied
        through by Z_e so that free motion, Z_e = 0, gives Z_t = h11)."""
        Z_e = wall_impedance(self.omega, K_e, B_e)
        return self.h11 - self.h12 * self.h21 * Z_e / (1.0 + self.h22 * Z_e)

    @property
    def eta(self) -> np.ndarray:
        """Llewellyn's η(ω) (eq. 15)."""
        p = self.h12 * self.h21
        return (-p.real + 2.0 * self.h11.real * self.h22.real) / np.abs(p)


def wall_impedance(omega: np.ndarray, K_e: float, B_e: float) -> np.ndarray:
    """Z_e(jω) = K_e/(jω) + B_e: f_e = Z_e·v_s for the spring-damper wall."""
    return K_e / (1j * np.asarray(omega)) + B_e


def two_port(p: Params, ctrl: ControllerSS, omega: np.ndarray,
             delay_steps: int | None = None) -> TwoPort:
    """The hybrid matrix of the sampled teleoperator (no hand, no wall) at ``omega``."""
    cl = closed_loop(p, ctrl, 0.0, 0.0, 0.0, 0.0, delay_steps)
    rows = [OUTPUTS.index("vbar_m"), OUTPUTS.index("vbar_s")]
    Y = freq_response(cl.A, cl.B, cl.C[rows], cl.D[rows], omega, cl.Ts)
    Y11, Y12, Y21, Y22 = Y[:, 0, 0], Y[:, 0, 1], Y[:, 1, 0], Y[:, 1, 1]
    det = Y11 * Y22 - Y12 * Y21
    return TwoPort(np.asarray(omega, dtype=np.float64), 1.0 / Y11, -Y12 / Y11, -Y21 / Y11,
                   -det / Y11)


def driving_point_impedance(p: Params, ctrl: ControllerSS, omega: np.ndarray, K_e: float,
                            B_e: float, delay_steps: int | None = None) -> np.ndarray:
    """f_h/v̄_m with the wall inside the sampled loop (no hand): Z_t measured directly, a
    cross-check of eq. 14 (equal to it at frequencies well below the sampling rate)."""
    cl = closed_loop(p, ctrl, 0.0, 0.0, K_e, B_e, delay_steps)
    r = OUTPUTS.index("vbar_m")
    Y = freq_response(cl.A, cl.B[:, :1], cl.C[r:r + 1], cl.D[r:r + 1, :1], omega, cl.Ts)
    return 1.0 / Y[:, 0, 0]
