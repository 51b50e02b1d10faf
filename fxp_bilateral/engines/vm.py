"""Compiled engines: the closed loop and the open loop over a batch.

The controller runs as the instruction table of :mod:`fxp_bilateral.engines.program` (read from
the one graph and its netlist), interpreted inside compiled code: per-step interpreter
overhead is gone, and one compilation serves every graph, parameter set and design. The same
source runs two ways:

* compiled by numba (``@njit``, int64 / float64), the fast path;
* as plain Python on object arrays of Python integers (:func:`pure`): the exact path for
  fixed-point designs whose intermediates do not fit int64 — slow, never wrong.

The bit-accurate step interprets the fixed-point program (engines/program.py): the netlist's
cell programs (``netlist/ir.py``), one instruction per primitive, each operand aligned by its
row of the per-instruction table ``T`` (columns :class:`PCol`), the instruction that writes a
cell's exact result also adding the bias, shifting, checking the range, saturating or
wrapping (``netlist/steps.py``). It knows no cell op and no rounding or overflow mode. The
float reference's step interprets the graph's ops (:class:`Code`).

Plant (docs/reference.md): RK4 with ``nsub`` sub-steps per period, forces held over the period
(zero-order hold), hand impedance on the master, unilateral wall on the slave, ADC
round-half-up + saturation.

Arguments are bundled in named tuples (numba takes them as heterogeneous tuples): the
program, the controller tables, the plant, the recorded traces and the accumulators.
"""
# mypy: ignore-errors

import math
from collections import namedtuple
from enum import IntEnum

import numpy as np

try:
    _PURE  # noqa: B018  (set to True by pure() before this source runs)
except NameError:
    _PURE = False

if _PURE:
    def _jit(f):
        return f
else:
    from numba import njit

    _jit = njit(cache=True, nogil=True, error_model="numpy")


class Code(IntEnum):
    """Opcodes of the float program (the float reference's cell programs,
    netlist/ir_float.py; engines/program.py), dispatched on ranges as :class:`PCode`."""

    ADD = 0
    SUB = 1
    MUL = 2
    NEG = 3
    SELECT = 4
    LT = 5
    LE = 6
    GT = 7
    GE = 8
    EQ = 9
    NE = 10
    AND = 11
    OR = 12
    NOT = 13
    FLOOR = 14
    ROM = 15  #: ROM[TAB + a]
    REPORT = 16
    PRIME = 17
    OUT = 18  #: an output code: a rounded half up, saturated to B … C (the float DAC model)


class PCode(IntEnum):
    """Opcodes of the fixed-point program (the netlist's cell primitives, netlist/ir.py;
    engines/program.py): one instruction per primitive, operands aligned by their row's
    shifts, the instruction that writes a cell's exact result also rounds and fits it. The
    interpreter dispatches on ranges (the order is part of the set): 0–2 arithmetic of two
    operands, 5–10 comparisons, 11–13 gates (tests/test_engines.py holds them)."""

    ADD = 0
    SUB = 1
    MUL = 2
    NEG = 3
    SELECT = 4
    LT = 5
    LE = 6
    GT = 7
    GE = 8
    EQ = 9
    NE = 10
    AND = 11
    OR = 12
    NOT = 13
    SHR = 14  #: floor shift right by the row's K
    ROM = 15  #: ROM[TAB + a]
    REPORT = 16  #: a clamp limited its operand: sat = 1 when a != 0
    PRIME = 17  #: a primed register on the first step: V[dst] = V[a]


class PIns(IntEnum):
    """Columns of the fixed-point program: opcode, destination slot, operand slots, the
    instruction's row in T, its cell's overflow flag (−1: none), its ROM's offset, and Q (1:
    round and fit the result by the row, into DST: the cell's exact result)."""

    OP = 0
    DST = 1
    A = 2
    B = 3
    C = 4
    ROW = 5
    FLAG = 6
    TAB = 7
    Q = 8


N_PINS = len(PIns)


class PCol(IntEnum):
    """Columns of the fixed-point program's per-instruction table T[b, row, :] (a design's
    shifts, literals are slots of V0)."""

    SA = 0  #: operand a's alignment shift (left)
    SB = 1
    SC = 2
    K = 3  #: SHR: the shift
    BIAS = 4  #: Q: AddBias constant (0: none)
    ODD = 5  #: Q: 1: AddBias also adds bit SH of the exact result (half-even)
    SH = 6  #: Q: > 0: ShiftRight by SH (floor); < 0: ShiftLeft by −SH; 0: Keep
    CHECK = 7  #: Q: 1: CheckRange against LO..HI (sticky flag, overflow count)
    LO = 8
    HI = 9
    WRAP = 10  #: with CHECK: 1 Wrap (modulo HI − LO + 1), 0 Saturate


N_PCOLS = len(PCol)


class Ins(IntEnum):
    """Columns of the float program: opcode, destination slot, operand slots, and a ROM
    read's offset."""

    OP = 0
    DST = 1
    A = 2
    B = 3
    C = 4
    TAB = 5


N_INS = len(Ins)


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


class Cmp(IntEnum):
    """Per-run comparison accumulators C[b, :] of closed_loop_fixed_vs_float."""

    POS_DIFF_MAX = 0
    POS_DIFF_SUM2 = 1
    FM_DIFF_MAX = 2
    FS_DIFF_MAX = 3
    FM_DIFF_SUM2 = 4
    FS_DIFF_SUM2 = 5
    STEPS_RUN = 6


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

if _PURE:  # plain int attributes: an IntEnum member's lookup costs about 1 µs in Python
    Code, Ins, Pl, St, Cmp, Wk, PCode, PIns, PCol = (
        type(e.__name__, (), {m.name: int(m) for m in e})
        for e in (Code, Ins, Pl, St, Cmp, Wk, PCode, PIns, PCol))

#: the program: the fixed-point instructions (n, N_PINS), register updates (n_reg, 2: slot,
#: source slot), the I/O slots (inputs, then outputs), the float instructions (n, N_INS)
Prog = namedtuple("Prog", "ins upd io fins")
#: a batch's controllers: initial values V0[b, slot] (constants), cell tables T[b, row, col],
#: the tables' entries ROM[b, :] (per table: its N entries, then its N − 1 steps)
Ctl = namedtuple("Ctl", "V0 T ROM")
#: a batch's plants: parameters P[b, Pl], trajectory segments SEG[b, s, 4] and their counts,
#: noise NOISE[b, k, 2], steps per run
Plant = namedtuple("Plant", "P SEG NSEG NOISE NSTEPS")
#: recorded traces: ADC codes, DAC codes, physical quantities (or empty when not recorded)
Trace = namedtuple("Trace", "code dac phys")
#: accumulators: metrics S, overflow counts OC and first overflow steps OF per cell, node
#: ranges R[b, slot, 2], and every node's value at the last step LAST[b, slot]
Acc = namedtuple("Acc", "S OC OF R LAST")


@_jit
def _step_fixed(prog, ctl, b, V, k, acc):
    """One controller step, bit-accurate: the cell programs' primitives (netlist/ir.py) as
    the fixed-point program's instructions, each operand aligned by its row's shift; the
    instruction that writes a cell's exact result rounds and fits it (the netlist's steps
    from T). Booleans are 0 or 1.

    Returns 1 if a clamp limited its operand (actuator saturation)."""
    PROG = prog.ins
    T = ctl.T
    OC = acc.OC
    OF = acc.OF
    sat = 0
    for i in range(PROG.shape[0]):
        op = PROG[i, PIns.OP]
        d = PROG[i, PIns.DST]
        j = PROG[i, PIns.ROW]
        if op <= PCode.MUL:  # the most frequent first: a sum, a difference, a product
            x = V[PROG[i, PIns.A]] << T[b, j, PCol.SA]
            y = V[PROG[i, PIns.B]] << T[b, j, PCol.SB]
            if op == PCode.MUL:
                t = x * y
            elif op == PCode.ADD:
                t = x + y
            else:
                t = x - y
        elif op == PCode.SELECT:
            if V[PROG[i, PIns.A]] != 0:
                t = V[PROG[i, PIns.B]] << T[b, j, PCol.SB]
            else:
                t = V[PROG[i, PIns.C]] << T[b, j, PCol.SC]
        elif op == PCode.NEG:
            t = -(V[PROG[i, PIns.A]] << T[b, j, PCol.SA])
        elif op <= PCode.NE:  # a comparison: a Boolean
            x = V[PROG[i, PIns.A]] << T[b, j, PCol.SA]
            y = V[PROG[i, PIns.B]] << T[b, j, PCol.SB]
            if op == PCode.LT:
                r = x < y
            elif op == PCode.LE:
                r = x <= y
            elif op == PCode.GT:
                r = x > y
            elif op == PCode.GE:
                r = x >= y
            elif op == PCode.EQ:
                r = x == y
            else:
                r = x != y
            V[d] = 1 if r else 0
            continue
        elif op <= PCode.NOT:  # Boolean gates
            a = V[PROG[i, PIns.A]]
            if op == PCode.NOT:
                V[d] = 1 - a
            elif op == PCode.AND:
                V[d] = 1 if (a != 0 and V[PROG[i, PIns.B]] != 0) else 0
            else:
                V[d] = 1 if (a != 0 or V[PROG[i, PIns.B]] != 0) else 0
            continue
        elif op == PCode.SHR:
            t = (V[PROG[i, PIns.A]] << T[b, j, PCol.SA]) >> T[b, j, PCol.K]
        elif op == PCode.ROM:
            t = ctl.ROM[b, PROG[i, PIns.TAB] + (V[PROG[i, PIns.A]] << T[b, j, PCol.SA])]
        elif op == PCode.REPORT:
            if V[PROG[i, PIns.A]] != 0:
                sat = 1
            continue
        else:  # PRIME: a primed register reads its source on the first step (x[k−1] = x[k])
            if k == 0:
                V[d] = V[PROG[i, PIns.A]]
            continue
        if PROG[i, PIns.Q] != 0:
            sh = T[b, j, PCol.SH]
            if sh > 0:  # AddBias, ShiftRight
                if T[b, j, PCol.ODD] != 0:
                    t = t + T[b, j, PCol.BIAS] + ((t >> sh) & 1)
                else:
                    t = t + T[b, j, PCol.BIAS]
                t = t >> sh
            elif sh < 0:  # ShiftLeft
                t = t << (-sh)
            if T[b, j, PCol.CHECK] != 0:
                lo = T[b, j, PCol.LO]
                hi = T[b, j, PCol.HI]
                if t > hi or t < lo:
                    fl = PROG[i, PIns.FLAG]
                    OC[b, fl] += 1
                    if OF[b, fl] < 0:
                        OF[b, fl] = k
                    if T[b, j, PCol.WRAP] == 0:
                        t = hi if t > hi else lo
                    else:
                        t = ((t - lo) & (hi - lo)) + lo
        V[d] = t
    return sat


@_jit
def _step_float(prog, ctl, b, V, k):
    """One controller step in float64: the float programs (netlist/ir_float.py); output
    codes round half up and saturate; Booleans are 0.0 or 1.0."""
    PROG = prog.fins
    sat = 0
    for i in range(PROG.shape[0]):
        op = PROG[i, Ins.OP]
        d = PROG[i, Ins.DST]
        a = V[PROG[i, Ins.A]]
        if op <= Code.MUL:
            c = V[PROG[i, Ins.B]]
            if op == Code.MUL:
                t = a * c
            elif op == Code.ADD:
                t = a + c
            else:
                t = a - c
        elif op == Code.SELECT:
            t = V[PROG[i, Ins.B]] if a != 0.0 else V[PROG[i, Ins.C]]
        elif op == Code.NEG:
            t = -a
        elif op <= Code.NE:
            c = V[PROG[i, Ins.B]]
            if op == Code.LT:
                r = a < c
            elif op == Code.LE:
                r = a <= c
            elif op == Code.GT:
                r = a > c
            elif op == Code.GE:
                r = a >= c
            elif op == Code.EQ:
                r = a == c
            else:
                r = a != c
            t = 1.0 if r else 0.0
        elif op <= Code.NOT:
            if op == Code.NOT:
                t = 1.0 - a
            elif op == Code.AND:
                t = 1.0 if (a != 0.0 and V[PROG[i, Ins.B]] != 0.0) else 0.0
            else:
                t = 1.0 if (a != 0.0 or V[PROG[i, Ins.B]] != 0.0) else 0.0
        elif op == Code.FLOOR:
            t = math.floor(a)
        elif op == Code.ROM:
            t = ctl.ROM[b, PROG[i, Ins.TAB] + int(a)]
        elif op == Code.OUT:
            t = math.floor(a + 0.5)
            if t > V[PROG[i, Ins.C]]:
                t = V[PROG[i, Ins.C]]
            elif t < V[PROG[i, Ins.B]]:
                t = V[PROG[i, Ins.B]]
        elif op == Code.REPORT:
            if a != 0.0:
                sat = 1
            continue
        else:  # PRIME
            if k == 0:
                V[d] = a
            continue
        V[d] = t
    return sat


@_jit
def _registers(UPD, V):
    """End of step: every register takes its source's value."""
    for i in range(UPD.shape[0]):
        V[UPD[i, 0]] = V[UPD[i, 1]]


@_jit
def _last(LAST, b, V):
    """Every node's value at the last step (an element loop: numba's slice assignment costs
    seconds of compilation in every kernel module)."""
    for i in range(V.shape[0]):
        LAST[b, i] = V[i]


@_jit
def _track(V, R, b):
    for i in range(V.shape[0]):
        v = V[i]
        if v < R[b, i, 0]:
            R[b, i, 0] = v
        if v > R[b, i, 1]:
            R[b, i, 1] = v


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


# The loops below come in twins, fixed and float, that differ only in the step they call:
# numba cannot cache a loop that takes the step as a function argument (measured: no cache
# hits with dispatcher arguments), and a compile on every start costs seconds. Everything
# they share lives in _sense, _period and _registers.


@_jit
def closed_loop_fixed(prog, ctl, plant, nsub, rec, track, b0, b1, trace, acc):
    """Closed loop, controller bit-accurate, runs b0..b1−1 of the batch."""
    IO = prog.io
    for b in range(b0, b1):
        V = ctl.V0[b].copy()
        W = np.zeros(N_WORK)
        for k in range(plant.NSTEPS[b]):
            f_h, f_e, cm, cs = _sense(plant, W, b, k)
            V[IO[0]] = cm
            V[IO[1]] = cs
            sat = _step_fixed(prog, ctl, b, V, k, acc)
            if track:
                _track(V, acc.R, b)
            dm = int(V[IO[2]])
            ds = int(V[IO[3]])
            _registers(prog.upd, V)
            if rec:
                trace.code[b, k, 0] = cm
                trace.code[b, k, 1] = cs
            _period(plant, W, acc.S, b, k, nsub, dm, ds, sat, f_h, f_e, rec, trace)


@_jit
def closed_loop_float(prog, ctl, plant, nsub, rec, track, b0, b1, trace, acc):
    """Closed loop, float64 reference controller, runs b0..b1−1 of the batch."""
    IO = prog.io
    for b in range(b0, b1):
        V = ctl.V0[b].copy()
        W = np.zeros(N_WORK)
        for k in range(plant.NSTEPS[b]):
            f_h, f_e, cm, cs = _sense(plant, W, b, k)
            V[IO[0]] = cm
            V[IO[1]] = cs
            sat = _step_float(prog, ctl, b, V, k)
            if track:
                _track(V, acc.R, b)
            dm = int(V[IO[2]])
            ds = int(V[IO[3]])
            _registers(prog.upd, V)
            if rec:
                trace.code[b, k, 0] = cm
                trace.code[b, k, 1] = cs
            _period(plant, W, acc.S, b, k, nsub, dm, ds, sat, f_h, f_e, rec, trace)


@_jit
def closed_loop_fixed_arm(prog, ctl, plant, nsub, rec, track, b0, b1, trace, acc):
    """Closed loop of planar2 devices, controller bit-accurate: rows b, b + 1 (b0 even) are
    one device's shoulder and elbow, stepped together through the coupled arms. (The joint
    loop is written out here: a helper function taking the bundles costs ~250 ns a call.)"""
    IO = prog.io
    for b in range(b0, b1, 2):
        V0 = ctl.V0[b].copy()
        V1 = ctl.V0[b + 1].copy()
        W0 = np.zeros(N_WORK)
        W1 = np.zeros(N_WORK)
        for k in range(plant.NSTEPS[b]):
            fh0, fe0, fh1, fe1, touch, cm0, cs0, cm1, cs1 = _arm_sense(plant, W0, W1, b, k)
            for j in range(2):
                V = V0 if j == 0 else V1
                cm = cm0 if j == 0 else cm1
                cs = cs0 if j == 0 else cs1
                V[IO[0]] = cm
                V[IO[1]] = cs
                sat = _step_fixed(prog, ctl, b + j, V, k, acc)
                if track:
                    _track(V, acc.R, b + j)
                dm = int(V[IO[2]])
                ds = int(V[IO[3]])
                _registers(prog.upd, V)
                if rec:
                    trace.code[b + j, k, 0] = cm
                    trace.code[b + j, k, 1] = cs
                if j == 0:
                    _account(plant, W0, acc.S, b, k, dm, ds, sat, fh0, fe0, touch, rec, trace)
                else:
                    _account(plant, W1, acc.S, b + 1, k, dm, ds, sat, fh1, fe1, touch, rec,
                             trace)
            _arm_period(plant, W0, W1, b, k, nsub)


@_jit
def closed_loop_float_arm(prog, ctl, plant, nsub, rec, track, b0, b1, trace, acc):
    """Closed loop of planar2 devices, float64 reference controller (as the fixed twin)."""
    IO = prog.io
    for b in range(b0, b1, 2):
        V0 = ctl.V0[b].copy()
        V1 = ctl.V0[b + 1].copy()
        W0 = np.zeros(N_WORK)
        W1 = np.zeros(N_WORK)
        for k in range(plant.NSTEPS[b]):
            fh0, fe0, fh1, fe1, touch, cm0, cs0, cm1, cs1 = _arm_sense(plant, W0, W1, b, k)
            for j in range(2):
                V = V0 if j == 0 else V1
                cm = cm0 if j == 0 else cm1
                cs = cs0 if j == 0 else cs1
                V[IO[0]] = cm
                V[IO[1]] = cs
                sat = _step_float(prog, ctl, b + j, V, k)
                if track:
                    _track(V, acc.R, b + j)
                dm = int(V[IO[2]])
                ds = int(V[IO[3]])
                _registers(prog.upd, V)
                if rec:
                    trace.code[b + j, k, 0] = cm
                    trace.code[b + j, k, 1] = cs
                if j == 0:
                    _account(plant, W0, acc.S, b, k, dm, ds, sat, fh0, fe0, touch, rec, trace)
                else:
                    _account(plant, W1, acc.S, b + 1, k, dm, ds, sat, fh1, fe1, touch, rec,
                             trace)
            _arm_period(plant, W0, W1, b, k, nsub)


@_jit
def open_loop_fixed(prog, ctl, CODES, NSTEPS, track, b0, b1, OUT, acc):
    """The bit-accurate controller alone on recorded input codes (vectors, comparisons): any
    number of inputs (CODES[b, k, :]) and outputs (OUT[b, k, :]), io = inputs + outputs."""
    IO = prog.io
    ni = CODES.shape[2]
    no = OUT.shape[2]
    for b in range(b0, b1):
        V = ctl.V0[b].copy()
        for k in range(NSTEPS[b]):
            for i in range(ni):
                V[IO[i]] = int(CODES[b, k, i])
            _step_fixed(prog, ctl, b, V, k, acc)
            if track:
                _track(V, acc.R, b)
            for i in range(no):
                OUT[b, k, i] = int(V[IO[ni + i]])
            if k == NSTEPS[b] - 1:
                _last(acc.LAST, b, V)
            _registers(prog.upd, V)


@_jit
def open_loop_float(prog, ctl, CODES, NSTEPS, track, b0, b1, OUT, acc):
    """The float reference controller alone on recorded input codes (as open_loop_fixed)."""
    IO = prog.io
    ni = CODES.shape[2]
    no = OUT.shape[2]
    for b in range(b0, b1):
        V = ctl.V0[b].copy()
        for k in range(NSTEPS[b]):
            for i in range(ni):
                V[IO[i]] = float(CODES[b, k, i])
            _step_float(prog, ctl, b, V, k)
            if track:
                _track(V, acc.R, b)
            for i in range(no):
                OUT[b, k, i] = int(V[IO[ni + i]])
            if k == NSTEPS[b] - 1:
                _last(acc.LAST, b, V)
            _registers(prog.upd, V)


@_jit
def closed_loop_fixed_vs_float(prog, ctl, fctl, REF, REFI, plant, LIM, nsub, b0, b1, acc, C):
    """Closed loop with the bit-accurate controller and, in lock-step, the float reference
    controller fed the same ADC codes (its own state, from reset): per run, the open-loop
    force differences (fixed vs float DAC codes) and the closed-loop position differences
    (ADC codes vs the float closed loop REF[REFI[b]] of the same scenario), with nothing
    recorded (word-length exploration: memory O(batch)).

    LIM[b] = (position, force, overflow) limits: a run stops early once one is exceeded (the
    maxima and the counts only grow, so its verdict is already known); C[b, STEPS_RUN] holds
    the number of steps run."""
    IO = prog.io
    none = Trace(np.zeros((1, 1, 2), dtype=np.int32), np.zeros((1, 1, 2), dtype=np.int32),
                 np.zeros((1, 1, 6)))  # nothing is recorded
    for b in range(b0, b1):
        V = ctl.V0[b].copy()
        VF = fctl.V0[b].copy()
        W = np.zeros(N_WORK)
        r = REFI[b]
        for k in range(plant.NSTEPS[b]):
            f_h, f_e, cm, cs = _sense(plant, W, b, k)
            V[IO[0]] = cm
            V[IO[1]] = cs
            sat = _step_fixed(prog, ctl, b, V, k, acc)
            VF[IO[0]] = float(cm)
            VF[IO[1]] = float(cs)
            _step_float(prog, fctl, b, VF, k)
            dm = int(V[IO[2]])
            ds = int(V[IO[3]])
            em = abs(dm - int(VF[IO[2]]))
            es = abs(ds - int(VF[IO[3]]))
            if em > C[b, Cmp.FM_DIFF_MAX]:
                C[b, Cmp.FM_DIFF_MAX] = em
            if es > C[b, Cmp.FS_DIFF_MAX]:
                C[b, Cmp.FS_DIFF_MAX] = es
            C[b, Cmp.FM_DIFF_SUM2] += em * em
            C[b, Cmp.FS_DIFF_SUM2] += es * es
            pm = abs(cm - REF[r, k, 0])
            ps = abs(cs - REF[r, k, 1])
            pmax = pm if pm > ps else ps
            if pmax > C[b, Cmp.POS_DIFF_MAX]:
                C[b, Cmp.POS_DIFF_MAX] = pmax
            C[b, Cmp.POS_DIFF_SUM2] += pm * pm + ps * ps
            _registers(prog.upd, V)
            _registers(prog.upd, VF)
            _period(plant, W, acc.S, b, k, nsub, dm, ds, sat, f_h, f_e, False, none)
            C[b, Cmp.STEPS_RUN] = k + 1
            if (k & 63) == 63 and (C[b, Cmp.POS_DIFF_MAX] > LIM[b, 0]
                                   or C[b, Cmp.FM_DIFF_MAX] > LIM[b, 1]
                                   or C[b, Cmp.FS_DIFF_MAX] > LIM[b, 1]
                                   or acc.OC[b].sum() > LIM[b, 2]):
                break


@_jit
def closed_loop_fixed_vs_float_arm(prog, ctl, fctl, REF, REFI, plant, LIM, nsub, b0, b1, acc,
                                   C):
    """closed_loop_fixed_vs_float for planar2 devices (rows b, b + 1: one device's joints,
    stepped together; both stop once either exceeds a limit)."""
    IO = prog.io
    none = Trace(np.zeros((1, 1, 2), dtype=np.int32), np.zeros((1, 1, 2), dtype=np.int32),
                 np.zeros((1, 1, 6)))  # nothing is recorded
    for b in range(b0, b1, 2):
        V0 = ctl.V0[b].copy()
        V1 = ctl.V0[b + 1].copy()
        VF0 = fctl.V0[b].copy()
        VF1 = fctl.V0[b + 1].copy()
        W0 = np.zeros(N_WORK)
        W1 = np.zeros(N_WORK)
        for k in range(plant.NSTEPS[b]):
            fh0, fe0, fh1, fe1, touch, cm0, cs0, cm1, cs1 = _arm_sense(plant, W0, W1, b, k)
            over = False
            for j in range(2):
                bj = b + j
                V = V0 if j == 0 else V1
                VF = VF0 if j == 0 else VF1
                cm = cm0 if j == 0 else cm1
                cs = cs0 if j == 0 else cs1
                V[IO[0]] = cm
                V[IO[1]] = cs
                sat = _step_fixed(prog, ctl, bj, V, k, acc)
                VF[IO[0]] = float(cm)
                VF[IO[1]] = float(cs)
                _step_float(prog, fctl, bj, VF, k)
                dm = int(V[IO[2]])
                ds = int(V[IO[3]])
                em = abs(dm - int(VF[IO[2]]))
                es = abs(ds - int(VF[IO[3]]))
                if em > C[bj, Cmp.FM_DIFF_MAX]:
                    C[bj, Cmp.FM_DIFF_MAX] = em
                if es > C[bj, Cmp.FS_DIFF_MAX]:
                    C[bj, Cmp.FS_DIFF_MAX] = es
                C[bj, Cmp.FM_DIFF_SUM2] += em * em
                C[bj, Cmp.FS_DIFF_SUM2] += es * es
                r = REFI[bj]
                pm = abs(cm - REF[r, k, 0])
                ps = abs(cs - REF[r, k, 1])
                pmax = pm if pm > ps else ps
                if pmax > C[bj, Cmp.POS_DIFF_MAX]:
                    C[bj, Cmp.POS_DIFF_MAX] = pmax
                C[bj, Cmp.POS_DIFF_SUM2] += pm * pm + ps * ps
                _registers(prog.upd, V)
                _registers(prog.upd, VF)
                if j == 0:
                    _account(plant, W0, acc.S, b, k, dm, ds, sat, fh0, fe0, touch, False, none)
                else:
                    _account(plant, W1, acc.S, b + 1, k, dm, ds, sat, fh1, fe1, touch, False,
                             none)
                C[bj, Cmp.STEPS_RUN] = k + 1
                if (k & 63) == 63 and (C[bj, Cmp.POS_DIFF_MAX] > LIM[bj, 0]
                                       or C[bj, Cmp.FM_DIFF_MAX] > LIM[bj, 1]
                                       or C[bj, Cmp.FS_DIFF_MAX] > LIM[bj, 1]
                                       or acc.OC[bj].sum() > LIM[bj, 2]):
                    over = True
            _arm_period(plant, W0, W1, b, k, nsub)
            if over:
                break


_pure_module = None


def pure():
    """This module's source run as plain Python (exact on Python integers, slow)."""
    global _pure_module
    if _PURE:
        raise RuntimeError("already the pure module")
    if _pure_module is None:
        import types

        with open(__file__, encoding="utf-8") as f:
            src = f.read()
        mod = types.ModuleType("fxp_bilateral._vm_pure")
        mod.__dict__["_PURE"] = True
        mod.__dict__["__file__"] = __file__
        exec(compile(src, __file__, "exec"), mod.__dict__)
        _pure_module = mod
    return _pure_module
