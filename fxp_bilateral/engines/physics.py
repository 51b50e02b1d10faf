"""The plants the closed loops step (docs/reference.md): the 1-DoF master and slave motors
and the planar2 arm, the hand, the wall, friction and the ADC — float64, compiled by numba
(also under the pure interpreter of :func:`.vm.pure`, whose exact path is the controller's).

RK4 with ``nsub`` sub-steps per period, forces held over the period (zero-order hold), hand
impedance on the master, unilateral wall on the slave, ADC round-half-up + saturation. The
per-run parameters, work vector and metric accumulators are laid out by :class:`Pl`,
:class:`Wk` and :class:`St`.
"""
# mypy: ignore-errors

import math
from collections import namedtuple
from enum import IntEnum

import numpy as np
from numba import njit

_jit = njit(cache=True, nogil=True, error_model="numpy")


class Pl(IntEnum):
    """Columns of the per-run plant and sensor parameters P[b, :]."""

    M_M = 0
    M_S = 1
    K_H = 2
    B_H = 3
    X_W = 4
    K_E = 5
    B_E = 6
    HAS_WALL = 7
    LSB_X = 8
    LSB_F = 9
    NOISE = 10  #: position noise sigma [LSB_x]
    DELAY = 11  #: 1: one period of computation delay
    ADC_LO = 12
    ADC_HI = 13
    TS = 14
    F_C = 15  #: Coulomb friction of each motor [N] (0: none)
    #: the planar2 arm (both joints' rows alike, params.Arm): link lengths [m], link
    #: masses [kg], home pose [rad]
    L1 = 16
    L2 = 17
    M1 = 18
    M2 = 19
    Q1 = 20
    Q2 = 21
    X0 = 22  #: the home pose's end-effector point (x, y) [m], from _arm_kin (engines.sim)
    Y0 = 23


N_PLANT = len(Pl)


class St(IntEnum):
    """Per-run metric accumulators S[b, :]."""

    SUM_E2 = 0
    MAX_E = 1
    SUM_EF2 = 2
    MAX_EF = 3
    SUM_EFC2 = 4
    N_CONTACT = 5
    PEAK_FH = 6
    PEAK_FE = 7
    PEAK_FM = 8
    PEAK_FS = 9
    SAT_STEPS = 10
    MAX_EFC = 11
    ADC_SAT_STEPS = 12  #: steps in which a position ADC clipped


class Wk(IntEnum):
    """Slots of the per-run plant work vector W."""

    XM = 0
    VM = 1
    XS = 2
    VS = 3
    FNM = 4  #: forces computed in this period (one period of delay)
    FNS = 5
    FAM = 6  #: forces acting in this period
    FAS = 7
    JSEG = 8  #: current trajectory segment
    ADC_SAT = 9  #: 1.0 when this step's ADC codes clipped (a position outside the range)


N_WORK = len(Wk)

#: a batch's plants: parameters P[b, Pl], trajectory segments SEG[b, s, 4] and their counts,
#: noise NOISE[b, k, 2], steps per run
Plant = namedtuple("Plant", "P SEG NSEG NOISE NSTEPS")
#: recorded traces: ADC codes, DAC codes, physical quantities (or empty when not recorded)
Trace = namedtuple("Trace", "code dac phys")


@_jit
def _hand(SEG, b, nseg, t, j):
    """Minimum-jerk hand target x_hd(t), ẋ_hd(t); j: current segment index."""
    while j < nseg - 1 and t >= SEG[b, j, 0] + SEG[b, j, 1]:
        j += 1
    t0 = SEG[b, j, 0]
    T = SEG[b, j, 1]
    x0 = SEG[b, j, 2]
    dx = SEG[b, j, 3] - x0
    s = (t - t0) / T
    if s <= 0.0:
        return x0, 0.0, j
    if s >= 1.0:
        return x0 + dx, 0.0, j
    s2 = s * s
    s3 = s2 * s
    return (x0 + dx * (10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s2),
            dx / T * (30.0 * s2 - 60.0 * s3 + 30.0 * s2 * s2), j)


@_jit
def _wall(x, v, x_w, K_e, B_e, has_wall):
    """Unilateral wall: f_e = max(0, K_e·(x − x_w) + B_e·v) when x > x_w."""
    if has_wall == 0.0 or x <= x_w:
        return 0.0
    f = K_e * (x - x_w) + B_e * v
    return f if f > 0.0 else 0.0


@_jit
def _friction_sign(v, f0, F_c):
    """The sign of the Coulomb friction over a sub-step (−F_c·sign acts), and whether the
    motor stays stuck: moving, friction opposes the motion; at rest (v = 0), it sticks while
    the force at rest f0 stays within ±F_c, else it breaks away against f0."""
    if F_c <= 0.0:
        return 0.0, False
    if v > 0.0:
        return 1.0, False
    if v < 0.0:
        return -1.0, False
    if abs(f0) <= F_c:
        return 0.0, True
    return (1.0 if f0 > 0.0 else -1.0), False


@_jit
def _plant_period(SEG, b, nseg, t, Ts, nsub, W, P):
    """RK4 over one period, ``nsub`` sub-steps, forces W[FAM], W[FAS] held (ZOH).

    m·a = f + fext − F_c·sign(v): master fext = f_h, slave fext = −f_e. Coulomb friction
    (docs/reference.md, the plant): its sign is fixed over a sub-step (:func:`_friction_sign`);
    a motor whose velocity changes sign within a sub-step stops there (v = 0), and sticks
    while the force at rest stays within ±F_c."""
    m_m = P[b, Pl.M_M]
    m_s = P[b, Pl.M_S]
    K_h = P[b, Pl.K_H]
    B_h = P[b, Pl.B_H]
    x_w = P[b, Pl.X_W]
    K_e = P[b, Pl.K_E]
    B_e = P[b, Pl.B_E]
    hw = P[b, Pl.HAS_WALL]
    F_c = P[b, Pl.F_C]
    f_m = W[Wk.FAM]
    f_s = W[Wk.FAS]
    xm = W[Wk.XM]
    vm = W[Wk.VM]
    xs = W[Wk.XS]
    vs = W[Wk.VS]
    j = int(W[Wk.JSEG])
    h = Ts / nsub
    for i in range(nsub):
        t0 = t + i * h
        xh0, vh0, j = _hand(SEG, b, nseg, t0, j)
        xh1, vh1, j = _hand(SEG, b, nseg, t0 + 0.5 * h, j)
        xh2, vh2, j = _hand(SEG, b, nseg, t0 + h, j)
        # master: m_m·a = f_m + f_h − F_c·sign, f_h = K_h·(x_hd − x) + B_h·(ẋ_hd − v)
        sm, stuck = _friction_sign(vm, f_m + K_h * (xh0 - xm) + B_h * vh0, F_c)
        if not stuck:
            fr = F_c * sm
            a1 = (f_m + K_h * (xh0 - xm) + B_h * (vh0 - vm) - fr) / m_m
            x2 = xm + 0.5 * h * vm
            v2 = vm + 0.5 * h * a1
            a2 = (f_m + K_h * (xh1 - x2) + B_h * (vh1 - v2) - fr) / m_m
            x3 = xm + 0.5 * h * v2
            v3 = vm + 0.5 * h * a2
            a3 = (f_m + K_h * (xh1 - x3) + B_h * (vh1 - v3) - fr) / m_m
            x4 = xm + h * v3
            v4 = vm + h * a3
            a4 = (f_m + K_h * (xh2 - x4) + B_h * (vh2 - v4) - fr) / m_m
            xm = xm + h / 6.0 * (vm + 2.0 * v2 + 2.0 * v3 + v4)
            vm = vm + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if sm * vm < 0.0:  # the velocity changed sign: friction stopped the motor
                vm = 0.0
        # slave: m_s·a = f_s − f_e − F_c·sign
        ss, stuck = _friction_sign(vs, f_s - _wall(xs, 0.0, x_w, K_e, B_e, hw), F_c)
        if not stuck:
            fr = F_c * ss
            a1 = (f_s - _wall(xs, vs, x_w, K_e, B_e, hw) - fr) / m_s
            x2 = xs + 0.5 * h * vs
            v2 = vs + 0.5 * h * a1
            a2 = (f_s - _wall(x2, v2, x_w, K_e, B_e, hw) - fr) / m_s
            x3 = xs + 0.5 * h * v2
            v3 = vs + 0.5 * h * a2
            a3 = (f_s - _wall(x3, v3, x_w, K_e, B_e, hw) - fr) / m_s
            x4 = xs + h * v3
            v4 = vs + h * a3
            a4 = (f_s - _wall(x4, v4, x_w, K_e, B_e, hw) - fr) / m_s
            xs = xs + h / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
            vs = vs + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if ss * vs < 0.0:
                vs = 0.0
    W[Wk.XM] = xm
    W[Wk.VM] = vm
    W[Wk.XS] = xs
    W[Wk.VS] = vs
    W[Wk.JSEG] = j


@_jit
def _adc(x, noise, LSB_x, lo, hi):
    """ADC: code = round_half_up(x/LSB_x + noise), saturated to the code range."""
    c = math.floor(x / LSB_x + noise + 0.5)
    if c > hi:
        c = hi
    elif c < lo:
        c = lo
    return int(c)


@_jit
def _sense(plant, W, b, k):
    """At t_k: hand force f_h, wall force f_e, and the two ADC codes: the teleoperator's
    interface, the controller's inputs 0 and 1 (master, slave position)."""
    P = plant.P
    tk = k * P[b, Pl.TS]
    xhd, vhd, j = _hand(plant.SEG, b, plant.NSEG[b], tk, int(W[Wk.JSEG]))
    W[Wk.JSEG] = j
    f_h = P[b, Pl.K_H] * (xhd - W[Wk.XM]) + P[b, Pl.B_H] * (vhd - W[Wk.VM])
    f_e = _wall(W[Wk.XS], W[Wk.VS], P[b, Pl.X_W], P[b, Pl.K_E], P[b, Pl.B_E],
                P[b, Pl.HAS_WALL])
    sigma = P[b, Pl.NOISE]
    nm = sigma * plant.NOISE[b, k, 0] if sigma > 0.0 else 0.0
    ns = sigma * plant.NOISE[b, k, 1] if sigma > 0.0 else 0.0
    adc_m = _adc(W[Wk.XM], nm, P[b, Pl.LSB_X], P[b, Pl.ADC_LO], P[b, Pl.ADC_HI])
    adc_s = _adc(W[Wk.XS], ns, P[b, Pl.LSB_X], P[b, Pl.ADC_LO], P[b, Pl.ADC_HI])
    clipped = (math.floor(W[Wk.XM] / P[b, Pl.LSB_X] + nm + 0.5) != adc_m
               or math.floor(W[Wk.XS] / P[b, Pl.LSB_X] + ns + 0.5) != adc_s)
    W[Wk.ADC_SAT] = 1.0 if clipped else 0.0
    return f_h, f_e, adc_m, adc_s


@_jit
def _account(plant, W, S, b, k, dm, ds, sat, f_h, f_e, contact, rec, trace):
    """After the controller: DAC timing, metrics and trace of one axis (``contact``: the
    slave touches a wall)."""
    P = plant.P
    LSB_f = P[b, Pl.LSB_F]
    if P[b, Pl.DELAY] == 0.0:  # forces act during [t_k, t_k+1)
        W[Wk.FAM] = dm * LSB_f
        W[Wk.FAS] = ds * LSB_f
    else:  # one period of computation delay
        W[Wk.FAM] = W[Wk.FNM]
        W[Wk.FAS] = W[Wk.FNS]
        W[Wk.FNM] = dm * LSB_f
        W[Wk.FNS] = ds * LSB_f
    e = W[Wk.XM] - W[Wk.XS]
    ef = f_h - f_e
    S[b, St.SUM_E2] += e * e
    if abs(e) > S[b, St.MAX_E]:
        S[b, St.MAX_E] = abs(e)
    S[b, St.SUM_EF2] += ef * ef
    if abs(ef) > S[b, St.MAX_EF]:
        S[b, St.MAX_EF] = abs(ef)
    if contact:
        S[b, St.SUM_EFC2] += ef * ef
        S[b, St.N_CONTACT] += 1.0
        if abs(ef) > S[b, St.MAX_EFC]:
            S[b, St.MAX_EFC] = abs(ef)
    if abs(f_h) > S[b, St.PEAK_FH]:
        S[b, St.PEAK_FH] = abs(f_h)
    if abs(f_e) > S[b, St.PEAK_FE]:
        S[b, St.PEAK_FE] = abs(f_e)
    if abs(W[Wk.FAM]) > S[b, St.PEAK_FM]:
        S[b, St.PEAK_FM] = abs(W[Wk.FAM])
    if abs(W[Wk.FAS]) > S[b, St.PEAK_FS]:
        S[b, St.PEAK_FS] = abs(W[Wk.FAS])
    S[b, St.SAT_STEPS] += sat
    S[b, St.ADC_SAT_STEPS] += W[Wk.ADC_SAT]
    if rec:
        trace.dac[b, k, 0] = dm
        trace.dac[b, k, 1] = ds
        trace.phys[b, k, 0] = W[Wk.XM]
        trace.phys[b, k, 1] = W[Wk.XS]
        trace.phys[b, k, 2] = f_h
        trace.phys[b, k, 3] = f_e
        trace.phys[b, k, 4] = W[Wk.VM]
        trace.phys[b, k, 5] = W[Wk.VS]


@_jit
def _period(plant, W, S, b, k, nsub, dm, ds, sat, f_h, f_e, rec, trace):
    """After the controller: DAC timing, metrics, trace, then the plant over the period.
    (:func:`_account` without the call: the independent axes' hot path stays as measured.)"""
    P = plant.P
    LSB_f = P[b, Pl.LSB_F]
    if P[b, Pl.DELAY] == 0.0:  # forces act during [t_k, t_k+1)
        W[Wk.FAM] = dm * LSB_f
        W[Wk.FAS] = ds * LSB_f
    else:  # one period of computation delay
        W[Wk.FAM] = W[Wk.FNM]
        W[Wk.FAS] = W[Wk.FNS]
        W[Wk.FNM] = dm * LSB_f
        W[Wk.FNS] = ds * LSB_f
    e = W[Wk.XM] - W[Wk.XS]
    ef = f_h - f_e
    S[b, St.SUM_E2] += e * e
    if abs(e) > S[b, St.MAX_E]:
        S[b, St.MAX_E] = abs(e)
    S[b, St.SUM_EF2] += ef * ef
    if abs(ef) > S[b, St.MAX_EF]:
        S[b, St.MAX_EF] = abs(ef)
    if f_e > 0.0:
        S[b, St.SUM_EFC2] += ef * ef
        S[b, St.N_CONTACT] += 1.0
        if abs(ef) > S[b, St.MAX_EFC]:
            S[b, St.MAX_EFC] = abs(ef)
    if abs(f_h) > S[b, St.PEAK_FH]:
        S[b, St.PEAK_FH] = abs(f_h)
    if f_e > S[b, St.PEAK_FE]:
        S[b, St.PEAK_FE] = f_e
    if abs(W[Wk.FAM]) > S[b, St.PEAK_FM]:
        S[b, St.PEAK_FM] = abs(W[Wk.FAM])
    if abs(W[Wk.FAS]) > S[b, St.PEAK_FS]:
        S[b, St.PEAK_FS] = abs(W[Wk.FAS])
    S[b, St.SAT_STEPS] += sat
    S[b, St.ADC_SAT_STEPS] += W[Wk.ADC_SAT]
    if rec:
        trace.dac[b, k, 0] = dm
        trace.dac[b, k, 1] = ds
        trace.phys[b, k, 0] = W[Wk.XM]
        trace.phys[b, k, 1] = W[Wk.XS]
        trace.phys[b, k, 2] = f_h
        trace.phys[b, k, 3] = f_e
        trace.phys[b, k, 4] = W[Wk.VM]
        trace.phys[b, k, 5] = W[Wk.VS]
    _plant_period(plant.SEG, b, plant.NSEG[b], k * P[b, Pl.TS], P[b, Pl.TS], nsub, W, P)


# --- the planar2 arm: joints b (shoulder) and b + 1 (elbow) of one device -------------------
# Joint k's axis coordinate is the arc of its link's tip, x_k = l_k·(q_k − q_k0), its force
# f_k = τ_k/l_k; W[b] and W[b + 1] hold x, v (= l_k·q̇_k) and the forces of each joint.


@_jit
def _arm_kin(P, b, q1, q2):
    """End effector (x, y) and Jacobian J = ∂p/∂q of the arm at (q1, q2) (q2 relative)."""
    l1 = P[b, Pl.L1]
    l2 = P[b, Pl.L2]
    s1 = math.sin(q1)
    c1 = math.cos(q1)
    s12 = math.sin(q1 + q2)
    c12 = math.cos(q1 + q2)
    return (l1 * c1 + l2 * c12, l1 * s1 + l2 * s12,
            -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12)


@_jit
def _arm_accel(P, b, mot1, mot2, q2, d1, d2, u1, u2):
    """Joint accelerations of M(q)·q̈ + C(q, q̇)·q̇ = u (u: joint torques, motors and
    external), uniform links, each geared motor's rotor inertia mot_k·l_k² on its joint's
    diagonal (the high-gear-ratio model, params.Arm)."""
    l1 = P[b, Pl.L1]
    l2 = P[b, Pl.L2]
    m1 = P[b, Pl.M1]
    m2 = P[b, Pl.M2]
    alpha = m1 * l1 * l1 / 3.0 + m2 * (l1 * l1 + l2 * l2 / 3.0)
    beta = m2 * l1 * l2 / 2.0
    delta = m2 * l2 * l2 / 3.0
    s2 = math.sin(q2)
    c2 = math.cos(q2)
    M11 = alpha + 2.0 * beta * c2 + mot1 * l1 * l1
    M12 = delta + beta * c2
    M22 = delta + mot2 * l2 * l2
    r1 = u1 + beta * s2 * (2.0 * d1 * d2 + d2 * d2)
    r2 = u2 - beta * s2 * d1 * d1
    det = M11 * M22 - M12 * M12
    return (M22 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


@_jit
def _arm_q(P, b, W0, W1, xi, vi):
    """Joint angles and rates from the axis coordinates W[xi], W[vi] of both joints."""
    l1 = P[b, Pl.L1]
    l2 = P[b, Pl.L2]
    return (P[b, Pl.Q1] + W0[xi] / l1, P[b, Pl.Q2] + W1[xi] / l2, W0[vi] / l1, W1[vi] / l2)


@_jit
def _arm_hand(P, b, q1, q2, d1, d2, xh0, vh0, xh1, vh1):
    """The hand's force at the master's end effector, K_h·(p_hd − p) + B_h·(ṗ_hd − ṗ) per
    Cartesian axis (axis k's K_h, B_h, targets from the home point), as joint torques Jᵀ·F."""
    x0 = P[b, Pl.X0]
    y0 = P[b, Pl.Y0]
    x, y, j11, j12, j21, j22 = _arm_kin(P, b, q1, q2)
    F1 = P[b, Pl.K_H] * (x0 + xh0 - x) + P[b, Pl.B_H] * (vh0 - (j11 * d1 + j12 * d2))
    F2 = P[b + 1, Pl.K_H] * (y0 + xh1 - y) + P[b + 1, Pl.B_H] * (vh1 - (j21 * d1 + j22 * d2))
    return j11 * F1 + j21 * F2, j12 * F1 + j22 * F2, F1, F2


@_jit
def _arm_wall(P, b, q1, q2, d1, d2):
    """The walls' force on the slave's end effector (per Cartesian axis k a unilateral wall
    at axis k's x_w from the home point, :func:`_wall`), as joint torques Jᵀ·F_e."""
    x0 = P[b, Pl.X0]
    y0 = P[b, Pl.Y0]
    x, y, j11, j12, j21, j22 = _arm_kin(P, b, q1, q2)
    F1 = _wall(x - x0, j11 * d1 + j12 * d2, P[b, Pl.X_W], P[b, Pl.K_E], P[b, Pl.B_E],
               P[b, Pl.HAS_WALL])
    F2 = _wall(y - y0, j21 * d1 + j22 * d2, P[b + 1, Pl.X_W], P[b + 1, Pl.K_E],
               P[b + 1, Pl.B_E], P[b + 1, Pl.HAS_WALL])
    return j11 * F1 + j21 * F2, j12 * F1 + j22 * F2, F1, F2


@_jit
def _arm_sense(plant, W0, W1, b, k):
    """At t_k, both joints: hand and wall forces in axis units (torque/l_k), and the ADC
    codes of the master's and the slave's joint (:func:`_sense`'s, per joint); ``contact``:
    a wall pushes."""
    P = plant.P
    tk = k * P[b, Pl.TS]
    xh0, vh0, j0 = _hand(plant.SEG, b, plant.NSEG[b], tk, int(W0[Wk.JSEG]))
    xh1, vh1, j1 = _hand(plant.SEG, b + 1, plant.NSEG[b + 1], tk, int(W1[Wk.JSEG]))
    W0[Wk.JSEG] = j0
    W1[Wk.JSEG] = j1
    q1, q2, d1, d2 = _arm_q(P, b, W0, W1, Wk.XM, Wk.VM)
    th1, th2, _, _ = _arm_hand(P, b, q1, q2, d1, d2, xh0, vh0, xh1, vh1)
    q1, q2, d1, d2 = _arm_q(P, b, W0, W1, Wk.XS, Wk.VS)
    te1, te2, F1, F2 = _arm_wall(P, b, q1, q2, d1, d2)
    cm0, cs0 = _arm_adc(plant, W0, b, k)
    cm1, cs1 = _arm_adc(plant, W1, b + 1, k)
    l1 = P[b, Pl.L1]
    l2 = P[b, Pl.L2]
    return (th1 / l1, te1 / l1, th2 / l2, te2 / l2, F1 > 0.0 or F2 > 0.0,
            cm0, cs0, cm1, cs1)


@_jit
def _arm_adc(plant, W, b, k):
    """A joint's two ADC codes, master and slave (as :func:`_sense`'s)."""
    P = plant.P
    sigma = P[b, Pl.NOISE]
    nm = sigma * plant.NOISE[b, k, 0] if sigma > 0.0 else 0.0
    ns = sigma * plant.NOISE[b, k, 1] if sigma > 0.0 else 0.0
    lsb = P[b, Pl.LSB_X]
    cm = _adc(W[Wk.XM], nm, lsb, P[b, Pl.ADC_LO], P[b, Pl.ADC_HI])
    cs = _adc(W[Wk.XS], ns, lsb, P[b, Pl.ADC_LO], P[b, Pl.ADC_HI])
    clipped = (math.floor(W[Wk.XM] / lsb + nm + 0.5) != cm
               or math.floor(W[Wk.XS] / lsb + ns + 0.5) != cs)
    W[Wk.ADC_SAT] = 1.0 if clipped else 0.0
    return cm, cs


@_jit
def _arm_rates(P, b, SEG, NSEG, t, j0, j1, y, tau):
    """dy/dt of the arms' state y = (master q1, q2, q̇1, q̇2, slave q1, q2, q̇1, q̇2) under
    the held motor torques tau (master 1, 2, slave 1, 2), the hand at time t."""
    xh0, vh0, j0 = _hand(SEG, b, NSEG[b], t, j0)
    xh1, vh1, j1 = _hand(SEG, b + 1, NSEG[b + 1], t, j1)
    th1, th2, _, _ = _arm_hand(P, b, y[0], y[1], y[2], y[3], xh0, vh0, xh1, vh1)
    am1, am2 = _arm_accel(P, b, P[b, Pl.M_M], P[b + 1, Pl.M_M], y[1], y[2], y[3],
                          tau[0] + th1, tau[1] + th2)
    te1, te2, _, _ = _arm_wall(P, b, y[4], y[5], y[6], y[7])
    as1, as2 = _arm_accel(P, b, P[b, Pl.M_S], P[b + 1, Pl.M_S], y[5], y[6], y[7],
                          tau[2] - te1, tau[3] - te2)
    dy = np.empty(8)
    dy[0] = y[2]
    dy[1] = y[3]
    dy[2] = am1
    dy[3] = am2
    dy[4] = y[6]
    dy[5] = y[7]
    dy[6] = as1
    dy[7] = as2
    return dy, j0, j1


@_jit
def _arm_period(plant, W0, W1, b, k, nsub):
    """RK4 over one period, ``nsub`` sub-steps, both arms, the motor torques
    l_k·W[FAM], l_k·W[FAS] held (ZOH)."""
    P = plant.P
    Ts = P[b, Pl.TS]
    l1 = P[b, Pl.L1]
    l2 = P[b, Pl.L2]
    y = np.empty(8)
    y[0], y[1], y[2], y[3] = _arm_q(P, b, W0, W1, Wk.XM, Wk.VM)
    y[4], y[5], y[6], y[7] = _arm_q(P, b, W0, W1, Wk.XS, Wk.VS)
    tau = np.empty(4)
    tau[0] = l1 * W0[Wk.FAM]
    tau[1] = l2 * W1[Wk.FAM]
    tau[2] = l1 * W0[Wk.FAS]
    tau[3] = l2 * W1[Wk.FAS]
    j0 = int(W0[Wk.JSEG])
    j1 = int(W1[Wk.JSEG])
    h = Ts / nsub
    t = k * Ts
    for i in range(nsub):
        t0 = t + i * h
        k1, j0, j1 = _arm_rates(P, b, plant.SEG, plant.NSEG, t0, j0, j1, y, tau)
        k2, j0, j1 = _arm_rates(P, b, plant.SEG, plant.NSEG, t0 + 0.5 * h, j0, j1,
                                y + 0.5 * h * k1, tau)
        k3, j0, j1 = _arm_rates(P, b, plant.SEG, plant.NSEG, t0 + 0.5 * h, j0, j1,
                                y + 0.5 * h * k2, tau)
        k4, j0, j1 = _arm_rates(P, b, plant.SEG, plant.NSEG, t0 + h, j0, j1,
                                y + h * k3, tau)
        y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    W0[Wk.XM] = l1 * (y[0] - P[b, Pl.Q1])
    W1[Wk.XM] = l2 * (y[1] - P[b, Pl.Q2])
    W0[Wk.VM] = l1 * y[2]
    W1[Wk.VM] = l2 * y[3]
    W0[Wk.XS] = l1 * (y[4] - P[b, Pl.Q1])
    W1[Wk.XS] = l2 * (y[5] - P[b, Pl.Q2])
    W0[Wk.VS] = l1 * y[6]
    W1[Wk.VS] = l2 * y[7]
    W0[Wk.JSEG] = j0
    W1[Wk.JSEG] = j1
