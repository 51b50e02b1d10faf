"""Compiled engines: the closed loop and the open loop over a batch (SPEC §4, §5, §10).

The controller runs as the instruction table of :mod:`fxp_bilateral.engines.program` (read from the
one graph), interpreted inside compiled code: per-step interpreter overhead is gone, and one
compilation serves every graph, parameter set and design. The same source runs two ways:

* compiled by numba (``@njit``, int64 / float64), the fast path;
* as plain Python on object arrays of Python integers (:func:`pure`): the exact path for
  fixed-point designs whose intermediates do not fit int64 — slow, never wrong.

Plant (SPEC §4): RK4 with ``nsub`` sub-steps per period, forces held over the period (ZOH),
hand impedance on the master, unilateral wall on the slave, ADC round-half-up + saturation.
"""
# mypy: ignore-errors

import math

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

#: plant-state slots of the per-run work vector (_ADCSAT: 1 when this step's ADC clipped)
_XM, _VM, _XS, _VS, _FNM, _FNS, _FAM, _FAS, _JSEG, _ADCSAT = range(10)


@_jit
def _step_fixed(PROG, T, b, V, k, OC, OF):
    """One controller step, bit-accurate (SPEC §5): exact result, round, overflow, per node.

    Returns 1 if a CLAMP node limited its operand (actuator saturation)."""
    sat = 0
    for i in range(PROG.shape[0]):
        op = PROG[i, 0]
        d = PROG[i, 1]
        a = V[PROG[i, 2]]
        if op == 5:  # primed register: x[k−1] = x[k] on the first step
            if k == 0:
                V[d] = a
            continue
        c = V[PROG[i, 3]]
        j = PROG[i, 4]
        if op == 2:
            t = a * c
        elif op == 0:
            t = (a << T[b, j, 0]) + (c << T[b, j, 1])
        elif op == 1:
            t = (a << T[b, j, 0]) - (c << T[b, j, 1])
        elif op == 3:
            t = -a
        else:
            t = a << T[b, j, 0]
            lim = c << T[b, j, 1]
            if t > lim:
                t = lim
                sat = 1
            elif t < -lim:
                t = -lim
                sat = 1
        sh = T[b, j, 2]
        if sh > 0:
            rm = T[b, j, 5]
            if rm == 0:  # truncate: floor
                r = t >> sh
            elif rm == 1:  # half-up: ties toward +inf
                r = (t + (1 << (sh - 1))) >> sh
            else:  # half-even, branch-free: a tie rounds up exactly when floor(t/2^sh) is odd
                r = (t + ((1 << (sh - 1)) - 1) + ((t >> sh) & 1)) >> sh
        elif sh < 0:
            r = t << (-sh)
        else:
            r = t
        lo = T[b, j, 3]
        hi = T[b, j, 4]
        if r > hi or r < lo:
            OC[b, j] += 1
            if OF[b, j] < 0:
                OF[b, j] = k
            if T[b, j, 6] == 0:
                r = hi if r > hi else lo
            else:
                r = ((r - lo) & (hi - lo)) + lo
        V[d] = r
    return sat


@_jit
def _step_float(PROG, T, b, V, k):
    """One controller step in float64 (SPEC §2); I/O outputs round half up and saturate."""
    sat = 0
    for i in range(PROG.shape[0]):
        op = PROG[i, 0]
        d = PROG[i, 1]
        a = V[PROG[i, 2]]
        if op == 5:
            if k == 0:
                V[d] = a
            continue
        c = V[PROG[i, 3]]
        j = PROG[i, 4]
        if op == 2:
            t = a * c
        elif op == 0:
            t = a + c
        elif op == 1:
            t = a - c
        elif op == 3:
            t = -a
        else:
            t = a
            if t > c:
                t = c
                sat = 1
            elif t < -c:
                t = -c
                sat = 1
        if T[b, j, 5] == 1:
            t = math.floor(t + 0.5)
            if t > T[b, j, 4]:
                t = float(T[b, j, 4])
            elif t < T[b, j, 3]:
                t = float(T[b, j, 3])
        V[d] = t
    return sat


@_jit
def _registers(UPD, V):
    """End of step: every register takes its source's value."""
    for i in range(UPD.shape[0]):
        V[UPD[i, 0]] = V[UPD[i, 1]]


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
    """Minimum-jerk hand target x_hd(t), ẋ_hd(t) (SPEC §4); j: current segment index."""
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
    """Unilateral wall: f_e = max(0, K_e·(x − x_w) + B_e·v) when x > x_w (SPEC §4)."""
    if has_wall == 0.0 or x <= x_w:
        return 0.0
    f = K_e * (x - x_w) + B_e * v
    return f if f > 0.0 else 0.0


@_jit
def _plant_period(SEG, b, nseg, t, Ts, nsub, W, P):
    """RK4 over one period, ``nsub`` sub-steps, forces W[_FAM], W[_FAS] held (ZOH).

    m·a = f + fext (SPEC §1): master fext = f_h, slave fext = −f_e."""
    m_m = P[b, 0]
    m_s = P[b, 1]
    K_h = P[b, 2]
    B_h = P[b, 3]
    x_w = P[b, 4]
    K_e = P[b, 5]
    B_e = P[b, 6]
    hw = P[b, 7]
    f_m = W[_FAM]
    f_s = W[_FAS]
    xm = W[_XM]
    vm = W[_VM]
    xs = W[_XS]
    vs = W[_VS]
    j = int(W[_JSEG])
    h = Ts / nsub
    for i in range(nsub):
        t0 = t + i * h
        xh0, vh0, j = _hand(SEG, b, nseg, t0, j)
        xh1, vh1, j = _hand(SEG, b, nseg, t0 + 0.5 * h, j)
        xh2, vh2, j = _hand(SEG, b, nseg, t0 + h, j)
        # master: m_m·a = f_m + f_h, f_h = K_h·(x_hd − x) + B_h·(ẋ_hd − v)
        a1 = (f_m + K_h * (xh0 - xm) + B_h * (vh0 - vm)) / m_m
        x2 = xm + 0.5 * h * vm
        v2 = vm + 0.5 * h * a1
        a2 = (f_m + K_h * (xh1 - x2) + B_h * (vh1 - v2)) / m_m
        x3 = xm + 0.5 * h * v2
        v3 = vm + 0.5 * h * a2
        a3 = (f_m + K_h * (xh1 - x3) + B_h * (vh1 - v3)) / m_m
        x4 = xm + h * v3
        v4 = vm + h * a3
        a4 = (f_m + K_h * (xh2 - x4) + B_h * (vh2 - v4)) / m_m
        xm = xm + h / 6.0 * (vm + 2.0 * v2 + 2.0 * v3 + v4)
        vm = vm + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        # slave: m_s·a = f_s − f_e
        a1 = (f_s - _wall(xs, vs, x_w, K_e, B_e, hw)) / m_s
        x2 = xs + 0.5 * h * vs
        v2 = vs + 0.5 * h * a1
        a2 = (f_s - _wall(x2, v2, x_w, K_e, B_e, hw)) / m_s
        x3 = xs + 0.5 * h * v2
        v3 = vs + 0.5 * h * a2
        a3 = (f_s - _wall(x3, v3, x_w, K_e, B_e, hw)) / m_s
        x4 = xs + h * v3
        v4 = vs + h * a3
        a4 = (f_s - _wall(x4, v4, x_w, K_e, B_e, hw)) / m_s
        xs = xs + h / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
        vs = vs + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    W[_XM] = xm
    W[_VM] = vm
    W[_XS] = xs
    W[_VS] = vs
    W[_JSEG] = j


@_jit
def _adc(x, noise, LSB_x, lo, hi):
    """ADC: code = round_half_up(x/LSB_x + noise), saturated to the code range (SPEC §4)."""
    c = math.floor(x / LSB_x + noise + 0.5)
    if c > hi:
        c = hi
    elif c < lo:
        c = lo
    return int(c)


@_jit
def _sense(SEG, NSEG, NOISE, P, W, b, k):
    """At t_k: hand force f_h, wall force f_e, and the two ADC codes (SPEC §4): the
    teleoperator's interface, the controller's inputs 0 and 1 (master, slave position)."""
    tk = k * P[b, 14]
    xhd, vhd, j = _hand(SEG, b, NSEG[b], tk, int(W[_JSEG]))
    W[_JSEG] = j
    f_h = P[b, 2] * (xhd - W[_XM]) + P[b, 3] * (vhd - W[_VM])
    f_e = _wall(W[_XS], W[_VS], P[b, 4], P[b, 5], P[b, 6], P[b, 7])
    sigma = P[b, 10]
    nm = sigma * NOISE[b, k, 0] if sigma > 0.0 else 0.0
    ns = sigma * NOISE[b, k, 1] if sigma > 0.0 else 0.0
    adc_m = _adc(W[_XM], nm, P[b, 8], P[b, 12], P[b, 13])
    adc_s = _adc(W[_XS], ns, P[b, 8], P[b, 12], P[b, 13])
    W[_ADCSAT] = 1.0 if (math.floor(W[_XM] / P[b, 8] + nm + 0.5) != adc_m or
                         math.floor(W[_XS] / P[b, 8] + ns + 0.5) != adc_s) else 0.0
    return f_h, f_e, adc_m, adc_s


@_jit
def _period(SEG, NSEG, NOISE, P, W, S, b, k, nsub, dm, ds, sat, f_h, f_e, rec,
            OUT_DAC, OUT_PHYS):
    """After the controller: DAC timing, metrics, trace, then the plant over the period."""
    LSB_f = P[b, 9]
    if P[b, 11] == 0.0:  # forces act during [t_k, t_k+1)
        W[_FAM] = dm * LSB_f
        W[_FAS] = ds * LSB_f
    else:  # one period of computation delay
        W[_FAM] = W[_FNM]
        W[_FAS] = W[_FNS]
        W[_FNM] = dm * LSB_f
        W[_FNS] = ds * LSB_f
    e = W[_XM] - W[_XS]
    ef = f_h - f_e
    S[b, 0] += e * e
    if abs(e) > S[b, 1]:
        S[b, 1] = abs(e)
    S[b, 2] += ef * ef
    if abs(ef) > S[b, 3]:
        S[b, 3] = abs(ef)
    if f_e > 0.0:
        S[b, 4] += ef * ef
        S[b, 5] += 1.0
        if abs(ef) > S[b, 11]:
            S[b, 11] = abs(ef)
    if abs(f_h) > S[b, 6]:
        S[b, 6] = abs(f_h)
    if f_e > S[b, 7]:
        S[b, 7] = f_e
    if abs(W[_FAM]) > S[b, 8]:
        S[b, 8] = abs(W[_FAM])
    if abs(W[_FAS]) > S[b, 9]:
        S[b, 9] = abs(W[_FAS])
    S[b, 10] += sat
    S[b, 12] += W[_ADCSAT]
    if rec:
        OUT_DAC[b, k, 0] = dm
        OUT_DAC[b, k, 1] = ds
        OUT_PHYS[b, k, 0] = W[_XM]
        OUT_PHYS[b, k, 1] = W[_XS]
        OUT_PHYS[b, k, 2] = f_h
        OUT_PHYS[b, k, 3] = f_e
        OUT_PHYS[b, k, 4] = W[_VM]
        OUT_PHYS[b, k, 5] = W[_VS]
    _plant_period(SEG, b, NSEG[b], k * P[b, 14], P[b, 14], nsub, W, P)


# The loops below come in twins, fixed and float, that differ only in the step they call:
# numba cannot cache a loop that takes the step as a function argument (measured: no cache
# hits with dispatcher arguments), and a compile on every start costs seconds. Everything
# they share lives in _sense, _period and _registers.


@_jit
def closed_loop_fixed(PROG, UPD, IO, V0, T, P, SEG, NSEG, NOISE, NSTEPS, nsub, rec, track,
                      b0, b1, OUT_CODE, OUT_DAC, OUT_PHYS, S, OC, OF, R):
    """Closed loop, controller bit-accurate, runs b0..b1−1 of the batch."""
    for b in range(b0, b1):
        V = V0[b].copy()
        W = np.zeros(10)
        for k in range(NSTEPS[b]):
            f_h, f_e, cm, cs = _sense(SEG, NSEG, NOISE, P, W, b, k)
            V[IO[0]] = cm
            V[IO[1]] = cs
            sat = _step_fixed(PROG, T, b, V, k, OC, OF)
            if track:
                _track(V, R, b)
            dm = int(V[IO[2]])
            ds = int(V[IO[3]])
            _registers(UPD, V)
            if rec:
                OUT_CODE[b, k, 0] = cm
                OUT_CODE[b, k, 1] = cs
            _period(SEG, NSEG, NOISE, P, W, S, b, k, nsub, dm, ds, sat, f_h, f_e, rec,
                    OUT_DAC, OUT_PHYS)


@_jit
def closed_loop_float(PROG, UPD, IO, V0, T, P, SEG, NSEG, NOISE, NSTEPS, nsub, rec, track,
                      b0, b1, OUT_CODE, OUT_DAC, OUT_PHYS, S, OC, OF, R):
    """Closed loop, float64 reference controller, runs b0..b1−1 of the batch."""
    for b in range(b0, b1):
        V = V0[b].copy()
        W = np.zeros(10)
        for k in range(NSTEPS[b]):
            f_h, f_e, cm, cs = _sense(SEG, NSEG, NOISE, P, W, b, k)
            V[IO[0]] = cm
            V[IO[1]] = cs
            sat = _step_float(PROG, T, b, V, k)
            if track:
                _track(V, R, b)
            dm = int(V[IO[2]])
            ds = int(V[IO[3]])
            _registers(UPD, V)
            if rec:
                OUT_CODE[b, k, 0] = cm
                OUT_CODE[b, k, 1] = cs
            _period(SEG, NSEG, NOISE, P, W, S, b, k, nsub, dm, ds, sat, f_h, f_e, rec,
                    OUT_DAC, OUT_PHYS)


@_jit
def open_loop_fixed(PROG, UPD, IO, V0, T, CODES, NSTEPS, track, b0, b1, OUT_DAC, OC, OF, R):
    """The bit-accurate controller alone on recorded input codes (vectors, comparisons): any
    number of inputs (CODES[b, k, :]) and outputs (OUT_DAC[b, k, :]), IO = inputs + outputs."""
    ni = CODES.shape[2]
    no = OUT_DAC.shape[2]
    for b in range(b0, b1):
        V = V0[b].copy()
        for k in range(NSTEPS[b]):
            for i in range(ni):
                V[IO[i]] = int(CODES[b, k, i])
            _step_fixed(PROG, T, b, V, k, OC, OF)
            if track:
                _track(V, R, b)
            for i in range(no):
                OUT_DAC[b, k, i] = int(V[IO[ni + i]])
            _registers(UPD, V)


@_jit
def open_loop_float(PROG, UPD, IO, V0, T, CODES, NSTEPS, track, b0, b1, OUT_DAC, OC, OF, R):
    """The float reference controller alone on recorded input codes (as open_loop_fixed)."""
    ni = CODES.shape[2]
    no = OUT_DAC.shape[2]
    for b in range(b0, b1):
        V = V0[b].copy()
        for k in range(NSTEPS[b]):
            for i in range(ni):
                V[IO[i]] = float(CODES[b, k, i])
            _step_float(PROG, T, b, V, k)
            if track:
                _track(V, R, b)
            for i in range(no):
                OUT_DAC[b, k, i] = int(V[IO[ni + i]])
            _registers(UPD, V)


#: per-run comparison accumulators C[b, :] of closed_loop_fixed_vs_float
CMP_FIELDS = ("pos_diff_max", "pos_diff_sum2", "fm_diff_max", "fs_diff_max", "fm_diff_sum2",
              "fs_diff_sum2", "steps_run")


@_jit
def closed_loop_fixed_vs_float(PROG, UPD, IO, V0, T, VF0, TF, REF, REFI, P, SEG, NSEG, NOISE,
                               NSTEPS, LIM, nsub, b0, b1, S, OC, OF, C):
    """Closed loop with the bit-accurate controller and, in lock-step, the float reference
    controller fed the same ADC codes (its own state, from reset): per run, the open-loop
    force differences (fixed vs float DAC codes) and the closed-loop position differences
    (ADC codes vs the float closed loop REF[REFI[b]] of the same scenario), with nothing
    recorded (word-length exploration: memory O(batch)).

    LIM[b] = (position, force, overflow) limits: a run stops early once one is exceeded (the
    maxima and the counts only grow, so its verdict is already known); C[b, 6] holds the
    number of steps run."""
    no_dac = np.zeros((1, 1, 2), dtype=np.int32)  # nothing is recorded
    no_phys = np.zeros((1, 1, 6))
    for b in range(b0, b1):
        V = V0[b].copy()
        VF = VF0[b].copy()
        W = np.zeros(10)
        r = REFI[b]
        for k in range(NSTEPS[b]):
            f_h, f_e, cm, cs = _sense(SEG, NSEG, NOISE, P, W, b, k)
            V[IO[0]] = cm
            V[IO[1]] = cs
            sat = _step_fixed(PROG, T, b, V, k, OC, OF)
            VF[IO[0]] = float(cm)
            VF[IO[1]] = float(cs)
            _step_float(PROG, TF, b, VF, k)
            dm = int(V[IO[2]])
            ds = int(V[IO[3]])
            em = abs(dm - int(VF[IO[2]]))
            es = abs(ds - int(VF[IO[3]]))
            if em > C[b, 2]:
                C[b, 2] = em
            if es > C[b, 3]:
                C[b, 3] = es
            C[b, 4] += em * em
            C[b, 5] += es * es
            pm = abs(cm - REF[r, k, 0])
            ps = abs(cs - REF[r, k, 1])
            pmax = pm if pm > ps else ps
            if pmax > C[b, 0]:
                C[b, 0] = pmax
            C[b, 1] += pm * pm + ps * ps
            _registers(UPD, V)
            _registers(UPD, VF)
            _period(SEG, NSEG, NOISE, P, W, S, b, k, nsub, dm, ds, sat, f_h, f_e, False,
                    no_dac, no_phys)
            C[b, 6] = k + 1
            if (k & 63) == 63 and (C[b, 0] > LIM[b, 0] or C[b, 2] > LIM[b, 1]
                                   or C[b, 3] > LIM[b, 1] or OC[b].sum() > LIM[b, 2]):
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
