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
cell's exact result also adding the bias, shifting, checking the range, saturating or wrapping
(``netlist/steps.py``). It knows no cell op and no rounding or overflow mode. The float
reference's step interprets the float programs (``netlist/ir_float.py``), one instruction per
primitive (:class:`Code`).

The plants the closed loops step are :mod:`.physics`'s (compiled in both modes).

Arguments are bundled in named tuples (numba takes them as heterogeneous tuples): the
program, the controller tables, the plant, the recorded traces and the accumulators.
"""
# mypy: ignore-errors

import math
from collections import namedtuple
from enum import IntEnum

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


class Cmp(IntEnum):
    """Per-run comparison accumulators C[b, :] of closed_loop_fixed_vs_float."""

    POS_DIFF_MAX = 0
    POS_DIFF_SUM2 = 1
    FM_DIFF_MAX = 2
    FS_DIFF_MAX = 3
    FM_DIFF_SUM2 = 4
    FS_DIFF_SUM2 = 5
    STEPS_RUN = 6
    POS_BEYOND = 7  #: steps with a position difference above LIM[b, 3]
    FORCE_BEYOND = 8  #: steps with a force difference (master or slave) above LIM[b, 4]


if _PURE:  # plain int attributes: an IntEnum member's lookup costs about 1 µs in Python
    Code, Ins, Cmp, PCode, PIns, PCol = (
        type(e.__name__, (), {m.name: int(m) for m in e})
        for e in (Code, Ins, Cmp, PCode, PIns, PCol))

#: the program: the fixed-point instructions (n, N_PINS), register updates (n_reg, 2: slot,
#: source slot), the I/O slots (inputs, then outputs), the float instructions (n, N_INS)
Prog = namedtuple("Prog", "ins upd io fins")
#: a batch's controllers: initial values V0[b, slot] (constants), cell tables T[b, row, col],
#: the tables' entries ROM[b, :] (per table: its N entries, then its N − 1 steps)
Ctl = namedtuple("Ctl", "V0 T ROM")
#: accumulators: metrics S, overflow counts OC (of them OH above the range: the rest below)
#: and first overflow steps OF per cell, node ranges R[b, slot, 2], and every node's value at
#: the last step LAST[b, slot]
Acc = namedtuple("Acc", "S OC OH OF R LAST")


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
    OH = acc.OH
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
                    if t > hi:
                        OH[b, fl] += 1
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
