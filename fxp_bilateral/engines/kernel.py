"""Compiled kernels: the controller's step as straight-line code, one more spelling of the
netlist's primitive steps beside C and the HDL.

The table interpreter (:mod:`.vm`) dispatches on an opcode and reads every operand slot and
every quantization step from tables, per cell and per step. A kernel is a module of
generated step functions (one statement list per cell, no dispatch, the slots as literals)
and register update, with the loops of ``templates/engines/loops.py.j2`` calling them (the
fixed and float twins written once); the plant, ADC and metrics are imported from
:mod:`.physics` and :mod:`.vm`, compiled and cached once with them. The table interpreter's
own module is the same loops on :mod:`.vm`'s step functions (:func:`table_source`). Kinds:

* **graph** kernels (``FXPB_KERNEL=graph``): the cells' operations, slots and flags are
  literals, the fixed-point steps (alignment shifts, bias, shift, range, wrap or saturate)
  are still read from the per-cell table ``T[b, j, :]`` at a literal row — so one kernel
  serves every design, parameter set and scenario of one graph, like the interpreter: a
  sweep or an optimisation round compiles nothing new;
* **design** kernels (``FXPB_KERNEL=design``): also every step and every constant folded as
  an immediate (branches of modes the design does not use left out) — one kernel per design.
  A design whose exact intermediates pass 62 bits (up to 128) but whose node words fit
  int64 gets a compiled design kernel whose wide cells compute in two int64 words
  (:mod:`.wide`).

``FXPB_KERNEL=auto`` (the default) weighs a kernel's compile against its saving
(:func:`kernel`); any other exact design (an unsigned 64-bit word, a wide table index) runs
the design kernel's source as plain Python on Python integers, compiling nothing.

The float reference's step is specialised by the graph in both (its only table column, the
output codes' rounding, is the graph's).

A kernel's source is written once to ``$XDG_CACHE_HOME/fxp-bilateral/kernels/`` under the
SHA-256 of its text (which names the hash of vm.py, physics.py and the loops) and imported
from there, so numba's own cache (``cache=True``) keeps the machine code beside it: a kernel
compiles once per machine.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ..netlist.netlist import INT64_BITS, Netlist
from ..templating import render, templates_dir
from . import physics, vm
from . import wide as W
from .program import Lowered, Program
from .pysource import Stmt, block, lines
from .vm import Code, Ins, PCode, PCol, PIns

__all__ = ["KERNELS", "cached", "expect_graph", "kernel", "kernel_kind", "step_sources",
           "use_kernel", "wide_kernel", "wide_pays", "wide_rows"]

#: the kinds of engine ``FXPB_KERNEL`` chooses from (module doc)
KERNELS = ("auto", "table", "graph", "design")
DEFAULT_KERNEL = "auto"



_override = threading.local()


@contextmanager
def use_kernel(kind: str) -> Iterator[None]:
    """Within (this thread): batches run on ``kind`` whatever ``FXPB_KERNEL`` says (the
    check of written vectors against the table interpreter; tests and benchmarks)."""
    if kind not in KERNELS:
        raise ValueError(f"unknown kernel kind {kind!r}")
    before = getattr(_override, "kind", None)
    _override.kind = kind
    try:
        yield
    finally:
        _override.kind = before


def kernel_kind() -> str:
    """The kind of :func:`use_kernel` within it, else ``FXPB_KERNEL`` (default
    :data:`DEFAULT_KERNEL`); an unknown value is an error."""
    forced = getattr(_override, "kind", None)
    if forced is not None:
        return str(forced)
    k = os.environ.get("FXPB_KERNEL", DEFAULT_KERNEL)
    if k not in KERNELS:
        from ..errors import UserError

        raise UserError(f"FXPB_KERNEL={k!r}: choose one of {', '.join(KERNELS)}")
    return k


_PCMP = {PCode.LT: "<", PCode.LE: "<=", PCode.GT: ">", PCode.GE: ">=", PCode.EQ: "==",
         PCode.NE: "!="}
_PARITH = {PCode.ADD: "+", PCode.SUB: "-", PCode.MUL: "*"}


class _Fixed:
    """Emits the bit-accurate step of one instruction of the fixed-point program (graph kind:
    shifts and steps read from T; design kind: shifts, steps, constants and literals as
    literals)."""

    def __init__(self, T: np.ndarray | None, consts: dict[int, int]) -> None:
        self.T = T  # one design's (n_rows, N_PCOLS) table, or None: read T[b, j, col]
        self.consts = consts  # constant and literal slot -> raw (design kind)

    def col(self, j: int, c: PCol) -> str:
        return f"T[b, {j}, {int(c)}]" if self.T is None else str(int(self.T[j, c]))

    def slot(self, s: int) -> str:
        return W.lit(self.consts[s]) if s in self.consts else f"v{s}"

    def shifted(self, s: int, j: int, c: PCol) -> str:
        if self.T is not None and int(self.T[j, c]) == 0:
            return self.slot(s)
        if self.T is not None and s in self.consts:  # a constant aligned in Python
            return W.lit(self.consts[s] << int(self.T[j, c]))
        return f"({self.slot(s)} << {self.col(j, c)})"

    def cell(self, r: np.ndarray) -> list[Stmt]:
        op, d, a, b, c, j = (int(r[i]) for i in (PIns.OP, PIns.DST, PIns.A, PIns.B, PIns.C,
                                                 PIns.ROW))
        A = self.slot(a)
        if op == PCode.PRIME:
            return [block("if k == 0:", f"v{d} = {A}")]
        if op == PCode.REPORT:
            return [block(f"if {A} != 0:", "sat = 1")]
        if op == PCode.NOT:
            return [f"v{d} = 1 - {A}"]
        sa, sb = self.shifted(a, j, PCol.SA), self.shifted(b, j, PCol.SB)
        if op in _PCMP:
            return [f"v{d} = 1 if {sa} {_PCMP[PCode(op)]} {sb} else 0"]
        if op == PCode.AND:
            return [f"v{d} = 1 if ({A} != 0 and {sb} != 0) else 0"]
        if op == PCode.OR:
            return [f"v{d} = 1 if ({A} != 0 or {sb} != 0) else 0"]
        out = self.operation(r, op, a, b, c, j)
        return out + (self.quantize(r, j) if int(r[PIns.Q]) else []) + [f"v{d} = t"]

    def operation(self, r: np.ndarray, op: int, a: int, b: int, c: int, j: int) -> list[Stmt]:
        sa, sb = self.shifted(a, j, PCol.SA), self.shifted(b, j, PCol.SB)
        if op in _PARITH:
            return [f"t = {sa} {_PARITH[PCode(op)]} {sb}"]
        if op == PCode.NEG:
            return [f"t = -{sa}"]
        if op == PCode.SELECT:
            return [block(f"if {self.slot(a)} != 0:", f"t = {sb}"),
                    block("else:", f"t = {self.shifted(c, j, PCol.SC)}")]
        if op == PCode.SHR:
            return [f"t = {sa} >> {self.col(j, PCol.K)}"]
        if op == PCode.ROM:
            return [f"t = ROM[b, {int(r[PIns.TAB])} + {sa}]"]
        raise AssertionError(f"opcode {PCode(op).name}: no kernel spelling")

    def quantize(self, r: np.ndarray, j: int) -> list[Stmt]:
        """AddBias, ShiftRight / ShiftLeft, CheckRange and Saturate / Wrap (netlist/steps.py)."""
        fl = int(r[PIns.FLAG])
        flag: list[Stmt] = [f"OC[b, {fl}] += 1", block("if t > hi:", f"OH[b, {fl}] += 1"),
                            block(f"if OF[b, {fl}] < 0:", f"OF[b, {fl}] = k")]
        if self.T is None:
            tb = f"T[b, {j}, {int(PCol.BIAS)}]"
            return [f"sh = T[b, {j}, {int(PCol.SH)}]",
                    block("if sh > 0:",
                          block(f"if T[b, {j}, {int(PCol.ODD)}] != 0:",
                                f"t = t + {tb} + ((t >> sh) & 1)"),
                          block("else:", f"t = t + {tb}"),
                          "t = t >> sh"),
                    block("elif sh < 0:", "t = t << (-sh)"),
                    block(f"if T[b, {j}, {int(PCol.CHECK)}] != 0:",
                          f"lo = T[b, {j}, {int(PCol.LO)}]", f"hi = T[b, {j}, {int(PCol.HI)}]",
                          block("if t > hi or t < lo:", flag,
                                block(f"if T[b, {j}, {int(PCol.WRAP)}] == 0:",
                                      "t = hi if t > hi else lo"),
                                block("else:", "t = ((t - lo) & (hi - lo)) + lo")))]
        T = self.T
        sh, out = int(T[j, PCol.SH]), list[Stmt]()
        if sh > 0:
            odd = f" + ((t >> {sh}) & 1)" if int(T[j, PCol.ODD]) else ""
            bias = int(T[j, PCol.BIAS])
            if bias or odd:
                out.append(f"t = t + {bias}{odd}")
            out.append(f"t = t >> {sh}")
        elif sh < 0:
            out.append(f"t = t << {-sh}")
        if int(T[j, PCol.CHECK]):
            lo, hi = int(T[j, PCol.LO]), int(T[j, PCol.HI])
            fit = (f"t = ((t - ({lo})) & {hi - lo}) + ({lo})" if int(T[j, PCol.WRAP])
                   else f"t = {hi} if t > {hi} else {lo}")
            flag[1] = block(f"if t > {hi}:", f"OH[b, {fl}] += 1")
            out.append(block(f"if t > {hi} or t < {lo}:", flag, fit))
        return out


class _Wide(_Fixed):
    """The design kind with double-word cells (:mod:`.wide`): the instructions in ``wide``
    (of cells whose exact intermediates pass 62 bits) compute in two 64-bit words, the others
    as :class:`_Fixed`."""

    def __init__(self, T: np.ndarray, consts: dict[int, int], wide: frozenset[int],
                 n_nodes: int) -> None:
        super().__init__(T, consts)
        self.wide = wide
        self.n_nodes = n_nodes
        #: temporaries of double-word instructions, held as two locals h<slot>, l<slot>
        self.pairs: set[int] = set()

    def load(self, hw: str, lw: str, s: int, j: int, c: PCol) -> list[Stmt]:
        """Operand slot ``s`` aligned by its shift (a constant aligned in Python: a literal
        shifted in the source would be folded by numba into an integer beyond int64; a
        double-word temporary from its two locals)."""
        assert self.T is not None
        if s in self.pairs:
            sh = int(self.T[j, c])
            return [f"{hw} = h{s}", f"{lw} = l{s}"] + (W.shl(hw, lw, sh) if sh else [])
        if s in self.consts:
            return W.const(hw, lw, self.consts[s] << int(self.T[j, c]))
        return W.load(hw, lw, self.slot(s), int(self.T[j, c]))

    def cell(self, r: np.ndarray) -> list[Stmt]:
        op, d, a, b, c, j = (int(r[i]) for i in (PIns.OP, PIns.DST, PIns.A, PIns.B, PIns.C,
                                                 PIns.ROW))
        if j not in self.wide or op in (PCode.PRIME, PCode.REPORT, PCode.AND, PCode.OR,
                                        PCode.NOT):
            return super().cell(r)
        if op in _PCMP:
            return (self.load("xh", "xl", a, j, PCol.SA) + self.load("yh", "yl", b, j, PCol.SB)
                    + [f"v{d} = 1 if {W.compare(_PCMP[PCode(op)], 'xh', 'xl', 'yh', 'yl')} "
                       "else 0"])
        out = self.operation_wide(r, op, a, b, c, j)
        if int(r[PIns.Q]):
            return out + self.quantize_wide(r, j) + [f"v{d} = _I(tl)"]
        assert d >= self.n_nodes  # a temporary: kept in double words, never stored
        self.pairs.add(d)
        return out + [f"h{d} = th", f"l{d} = tl"]

    def operation_wide(self, r: np.ndarray, op: int, a: int, b: int, c: int, j: int
                       ) -> list[Stmt]:
        """The instruction's operation on (th, tl)."""
        if op == PCode.MUL:  # of int64 operands, unshifted (a product's own words)
            assert self.T is not None and int(self.T[j, PCol.SA]) == 0 == int(self.T[j, PCol.SB])
            assert a not in self.pairs and b not in self.pairs
            return W.mul("th", "tl", self.slot(a), self.slot(b))
        if op in (PCode.ADD, PCode.SUB):
            f = W.add if op == PCode.ADD else W.sub
            return (self.load("xh", "xl", a, j, PCol.SA) + self.load("yh", "yl", b, j, PCol.SB)
                    + f("th", "tl", "xh", "xl", "yh", "yl"))
        if op == PCode.NEG:
            return self.load("xh", "xl", a, j, PCol.SA) + W.neg("th", "tl", "xh", "xl")
        if op == PCode.SELECT:
            return [block(f"if {self.slot(a)} != 0:", self.load("th", "tl", b, j, PCol.SB)),
                    block("else:", self.load("th", "tl", c, j, PCol.SC))]
        if op == PCode.SHR:
            assert self.T is not None
            k = int(self.T[j, PCol.K])
            return self.load("th", "tl", a, j, PCol.SA) + (W.shr("th", "tl", k) if k else [])
        raise ValueError(f"no double-word spelling of opcode {PCode(op).name}")

    def quantize_wide(self, r: np.ndarray, j: int) -> list[Stmt]:
        """AddBias, ShiftRight / ShiftLeft, CheckRange, Saturate / Wrap on (th, tl); the
        result (in the node's word, at most 64 bits) in tl."""
        assert self.T is not None
        T, fl = self.T, int(r[PIns.FLAG])
        sh, out = int(T[j, PCol.SH]), list[Stmt]()
        if sh > 0:
            if int(T[j, PCol.ODD]):
                out += [f"ob_ = {W.bit('th', 'tl', sh)}"]
            bias = int(T[j, PCol.BIAS])
            if bias:
                out += W.const("bh_", "bl_", bias) + W.add("th", "tl", "th", "tl", "bh_", "bl_")
            if int(T[j, PCol.ODD]):
                out += W.add("th", "tl", "th", "tl", W.ulit(0), "ob_")
            out += W.shr("th", "tl", sh)
        elif sh < 0:
            out += W.shl("th", "tl", -sh)
        if int(T[j, PCol.CHECK]):
            lo, hi = int(T[j, PCol.LO]), int(T[j, PCol.HI])
            (hh, hl), (lh, ll) = W.split(hi), W.split(lo)
            over = W.less(W.ulit(hh), W.ulit(hl), "th", "tl")
            under = W.less("th", "tl", W.ulit(lh), W.ulit(ll))
            if int(T[j, PCol.WRAP]):
                n = (hi - lo + 1).bit_length() - 1
                fit = [] if n == 64 else [f"tl = ((tl - {W.ulit(lo)}) & {W.mask(n)}) + "
                                          f"{W.ulit(lo)}"]
            else:
                fit = [f"tl = {W.ulit(hi)} if {over} else {W.ulit(lo)}"]
            out.append(block(f"if {over} or {under}:", f"OC[b, {fl}] += 1",
                             block(f"if {over}:", f"OH[b, {fl}] += 1"),
                             block(f"if OF[b, {fl}] < 0:", f"OF[b, {fl}] = k"), fit))
        return out


_FCMP = {Code.LT: "<", Code.LE: "<=", Code.GT: ">", Code.GE: ">=", Code.EQ: "==",
         Code.NE: "!="}
_FARITH = {Code.ADD: "+", Code.SUB: "-", Code.MUL: "*"}


def _float_cell(r: np.ndarray) -> list[Stmt]:
    """The float reference's step of one instruction of the float program (vm._step_float,
    specialised)."""
    op, d, a, b, c = (int(r[i]) for i in (Ins.OP, Ins.DST, Ins.A, Ins.B, Ins.C))
    A, B, C = f"v{a}", f"v{b}", f"v{c}"
    if op == Code.PRIME:
        return [block("if k == 0:", f"v{d} = {A}")]
    if op == Code.REPORT:
        return [block(f"if {A} != 0.0:", "sat = 1")]
    if op in _FARITH:
        return [f"v{d} = {A} {_FARITH[Code(op)]} {B}"]
    if op in _FCMP:
        return [f"v{d} = 1.0 if {A} {_FCMP[Code(op)]} {B} else 0.0"]
    if op == Code.NEG:
        return [f"v{d} = -{A}"]
    if op == Code.SELECT:
        return [f"v{d} = {B} if {A} != 0.0 else {C}"]
    if op == Code.NOT:
        return [f"v{d} = 1.0 - {A}"]
    if op == Code.AND:
        return [f"v{d} = 1.0 if ({A} != 0.0 and {B} != 0.0) else 0.0"]
    if op == Code.OR:
        return [f"v{d} = 1.0 if ({A} != 0.0 or {B} != 0.0) else 0.0"]
    if op == Code.FLOOR:
        return [f"v{d} = math.floor({A})"]
    if op == Code.ROM:
        return [f"v{d} = ROM[b, {int(r[Ins.TAB])} + int({A})]"]
    if op == Code.OUT:
        return [f"t = math.floor({A} + 0.5)", block(f"if t > {C}:", f"t = {C}"),
                block(f"elif t < {B}:", f"t = {B}"), f"v{d} = t"]
    raise AssertionError(f"opcode {Code(op).name}: no kernel spelling")


#: operand slots each float opcode reads (A, B, C)
_ARITY = {Code.NEG: 1, Code.NOT: 1, Code.PRIME: 1, Code.FLOOR: 1, Code.ROM: 1,
          Code.REPORT: 1, Code.SELECT: 3, Code.OUT: 3}
#: and each fixed-point one
_PARITY = {PCode.NEG: 1, PCode.NOT: 1, PCode.PRIME: 1, PCode.SHR: 1, PCode.ROM: 1,
           PCode.REPORT: 1, PCode.SELECT: 3}


def _slots(rows: np.ndarray, arity: Any, prime: int, report: int | None = None,
           cols: Any = Ins) -> tuple[list[int], list[int]]:
    """The slots a step reads before writing them (inputs, registers, constants: loaded into
    locals first) and the slots it writes (stored back at its end), in order."""
    read: list[int] = []
    written: set[int] = set()
    order: list[int] = []
    for r in rows:
        op = int(r[cols.OP])
        for s in [int(r[i]) for i in (cols.A, cols.B, cols.C)][:arity.get(op, 2)]:
            if s not in written and s not in read:
                read.append(s)
        if op == report:
            continue
        d = int(r[cols.DST])
        if op == prime and d not in read:
            read.append(d)  # a primed register keeps its value after the first step
        if d not in written:
            written.add(d)
            order.append(d)
    return read, order


def step_sources(prog: Program, fixed: np.ndarray, T: np.ndarray | None = None,
                 consts: dict[int, int] | None = None, wide: frozenset[int] = frozenset()
                 ) -> str:
    """The two generated step functions of a program: the fixed-point one of the
    instructions ``fixed`` (engines/program.py: the cell programs' primitives), the float
    one of the graph. The graph kind when ``T`` is None, else the design kind of that table
    and those constants and literals (slot -> raw), the instructions in ``wide`` in double
    words (:class:`_Wide`)."""
    n_nodes = len(prog.graph)
    fx = (_Wide(T, consts or {}, wide, n_nodes) if wide and T is not None
          else _Fixed(T, consts or {}))
    body_fixed: list[Stmt] = []
    body_float: list[Stmt] = []
    names = [n.name for n in prog.graph]

    def label(s: int) -> str:
        return names[s] if s < len(names) else f"t{s}"
    for r in fixed:
        op = PCode(int(r[PIns.OP]))
        body_fixed += [f"# {label(int(r[PIns.DST]))} ({op.name.lower()})"] + fx.cell(r)
    for r in prog.instructions:
        op_f = Code(int(r[Ins.OP]))
        body_float += [f"# {label(int(r[Ins.DST]))} ({op_f.name.lower()})"] + _float_cell(r)
    read_x, written_x = _slots(fixed, _PARITY, PCode.PRIME, PCode.REPORT, PIns)
    read_f, written_f = _slots(prog.instructions, _ARITY, Code.PRIME, Code.REPORT)
    load_fixed = [f"v{x} = V[{x}]" for x in read_x if x not in fx.consts]
    load_float = [f"v{x} = V[{x}]" for x in read_f]
    store_x = [f"V[{x}] = v{x}" for x in written_x if x < n_nodes]  # not the temporaries
    store_f = [f"V[{x}] = v{x}" for x in written_f if x < n_nodes]
    step_fixed = block(
        "def _step_fixed(prog, ctl, b, V, k, acc):",
        '"""One controller step, bit-accurate (generated, kernel.py): the values in',
        'locals, loaded first and stored back at the end."""',
        "T = ctl.T", "ROM = ctl.ROM", "OC = acc.OC", "OH = acc.OH", "OF = acc.OF", "sat = 0",
        load_fixed, body_fixed, store_x, "return sat")
    step_float = block(
        "def _step_float(prog, ctl, b, V, k):",
        '"""One controller step in float64 (generated, kernel.py)."""', "ROM = ctl.ROM",
        "sat = 0", load_float, body_float, store_f, "return sat")
    return "\n".join(lines(["@_jit", step_fixed, "", "", "@_jit", step_float, "", ""]))


#: what a kernel module's loops call, imported from :mod:`.physics` (the plant) and :mod:`.vm`
#: (the table module: its step functions too), compiled once with them
_PHYSICS = ("N_WORK", "Trace", "_account", "_arm_period", "_arm_sense", "_period", "_sense")
_VM = ("Cmp", "_last", "_track")
_VM_STEPS = ("_step_fixed", "_step_float", "_registers")
#: the loops' template (rendered into every engine module) and the sources whose helpers numba
#: links into a module's cached machine code (their hash is in every module's key)
LOOPS_TEMPLATE = "engines/loops.py.j2"
#: the head of every engine module: what it holds, its imports and the numba decorator
HEADER_TEMPLATE = "engines/header.py.j2"
_loaded: dict[str, ModuleType] = {}
_lock = threading.RLock()


@cache
def _parts() -> tuple[str, str]:
    """The hash of the sources an engine module links (a change to vm.py's or physics.py's
    helpers or to the loops changes every module's key) and the rendered loops (once per
    process)."""
    h = hashlib.sha256()
    for f in (vm.__file__, physics.__file__, templates_dir() / LOOPS_TEMPLATE):
        h.update(Path(f).read_bytes())
    return h.hexdigest()[:16], render(LOOPS_TEMPLATE)


@cache
def _header(what: str, vm_names: tuple[str, ...]) -> str:
    sha, _ = _parts()
    return render(HEADER_TEMPLATE, what=what, sha=sha, physics="(" + ", ".join(_PHYSICS) + ")",
                  vm="(" + ", ".join(vm_names) + ")")


def registers_source(prog: Program) -> str:
    """The end of a step as straight-line code: every register takes its source's value, in
    the order of :func:`.vm._registers`."""
    body = [f"V[{int(d)}] = V[{int(s)}]" for d, s in prog.updates] or ["pass"]
    return "\n".join(lines([
        "@_jit", block("def _registers(UPD, V):",
                       '"""End of step (generated, kernel.py): registers take their sources."""',
                       body), "", "", ""]))


def module_source(steps: str, registers: str) -> str:
    """A kernel module: the header, the generated step functions and register update, and
    the loops calling them."""
    return (_header("the step functions and the register update of one controller graph or "
                    "design, spelled from its netlist", _VM) + steps + registers + _parts()[1])


@cache
def table_source() -> str:
    """The table interpreter's module: the loops calling :mod:`.vm`'s step functions (which
    interpret a batch's instruction tables)."""
    return _header("the table interpreter's loops, on vm.py's step functions",
                   _VM + _VM_STEPS) + _parts()[1]


@cache
def _process_dir() -> Path:
    """FXPB_NO_CACHE: one folder of kernels for this process, removed when it exits."""
    import atexit
    import shutil

    d = Path(tempfile.mkdtemp(prefix="fxpb-kernels-"))
    atexit.register(shutil.rmtree, d, ignore_errors=True)
    return d


def _kernel_dir() -> Path:
    from ..fileio import cache_dir

    d = cache_dir("kernels")
    if d is None:  # FXPB_NO_CACHE
        return _process_dir()
    d.mkdir(parents=True, exist_ok=True)
    return d


def load_source(src: str) -> ModuleType:
    """Import a kernel module's source from the kernel cache (written once, atomically)."""
    key = _key(src)
    with _lock:  # one loader per process at a time (threads calling simulate)
        if key in _loaded:
            return _loaded[key]
        name = f"fxpb_kernel_{key}"
        path = _kernel_dir() / f"{name}.py"
        if not path.is_file() or path.read_text(encoding="utf-8") != src:
            tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
            tmp.write_text(src, encoding="utf-8")
            os.replace(tmp, path)  # atomic: another process sees the old file or this one
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        _loaded[key] = mod
        return mod


def one_design(ctl: Any) -> bool:
    """Every row of the batch is the same design (tables and constants)."""
    T, V0 = ctl.T, ctl.V0
    return bool(len(T) > 0 and (T == T[0]).all() and (V0 == V0[0]).all())


_pure_loaded: dict[str, ModuleType] = {}


def pure_source(src: str) -> ModuleType:
    """A kernel module's source run as plain Python on Python integers (the exact path for
    intermediates above 62 bits, like :func:`.vm.pure`), on the pure module's helpers: no
    compilation."""
    key = _key(src)
    if key not in _pure_loaded:
        mod = ModuleType(f"fxpb_kernel_pure_{key}")
        base = vm.pure().__dict__
        mod.__dict__.update({k: base[k] for k in (*_VM, *_VM_STEPS, "_jit")})
        mod.__dict__.update({k: getattr(physics, k) for k in _PHYSICS})
        mod.__dict__["_PURE"] = True
        exec(compile(src, f"<fxpb kernel {key}>", "exec"), mod.__dict__)  # noqa: S102
        _pure_loaded[key] = mod
    return _pure_loaded[key]


def wide_rows(nl: Netlist, low: Lowered) -> frozenset[int] | None:
    """The instructions (rows of ``low``, the design's program) of the cells whose exact
    intermediates exceed 62 bits: the double-word kernel computes them in two words; None
    when no compiled kernel can run the design: a node word wider than int64, or a wide
    ROM read (a table's index has no double-word spelling)."""
    if not nl.words_fit_int64:
        return None
    cells = nl.computing
    rows = frozenset(i for i, c in enumerate(low.cells)
                     if c >= 0 and cells[c].work_bits > INT64_BITS)
    if any(int(low.instructions[i, PIns.OP]) == PCode.ROM for i in rows):
        return None
    return rows


def _wide_source(prog: Program, nl: Netlist) -> str:
    from .program import const_row, lower_programs

    low = lower_programs(nl, prog.graph)
    rows = wide_rows(nl, low)
    if rows is None:
        raise ValueError("this design has no compiled kernel (wide_rows is None)")
    consts = {int(s): int(v) for s, v in zip(prog.const_slots, const_row(nl), strict=True)}
    consts |= dict(zip(low.lit_slots, low.lit_values, strict=True))
    return module_source(step_sources(prog, low.instructions, low.table, consts, rows),
                         registers_source(prog))


#: the double-word kernel's source per (program, netlist): ``wide_pays`` and ``wide_kernel``
#: both ask for it on every batch of a wide design (~20 ms to generate)
_wide_src: dict[tuple[int, int], tuple[Program, Netlist, str]] = {}


def _wide_source_memo(prog: Program, nl: Netlist) -> str:
    hit = _wide_src.get((id(prog), id(nl)))
    if hit is None or hit[0] is not prog or hit[1] is not nl:
        if len(_wide_src) > 64:
            _wide_src.clear()
        hit = (prog, nl, _wide_source(prog, nl))
        _wide_src[(id(prog), id(nl))] = hit
    return hit[2]


def wide_kernel(prog: Program, nl: Netlist) -> ModuleType:
    """The compiled design kernel of a design with intermediates above 62 bits: int64 node
    values, double-word cells (:func:`wide_rows` must not be None). It reads no per-cell
    table (every step is a literal): the batch's ``T`` may be any int64 array."""
    return load_source(_wide_source_memo(prog, nl))


#: what ``auto`` weighs for a double-word kernel (bench/bench.py): its cold compile (open and
#: closed loop of the WL-40 design, about 8 s) and its saving per step against the
#: Python-integer interpreter (4.4 k steps/s: 230 µs a step)
WIDE_COMPILE_S, WIDE_SAVING_S = 10.0, 230e-6


def wide_pays(prog: Program, nl: Netlist, steps: int) -> bool:
    """Whether a batch of ``steps`` controller steps runs the double-word kernel: always
    under ``FXPB_KERNEL=design``; under ``auto`` when it is compiled in the cache or the
    batch pays its compile (about 43 k steps)."""
    if kernel_kind() == "design":
        return True
    return steps * WIDE_SAVING_S > WIDE_COMPILE_S or cached(_wide_source_memo(prog, nl))


#: what ``auto`` weighs (bench/bench.py, section 7, on a 2-core machine): a kernel module's
#: cold compile (fixed open and closed loop) and its saving per controller step against the
#: table interpreter — compiling pays for a batch of more than COMPILE_S / SAVING_S steps
COMPILE_S = {"graph": 20.0, "design": 5.5}
SAVING_S = {"graph": 100e-9, "design": 170e-9}


#: controller steps the current command expects to run on one graph in all (a search: many
#: batches of different designs), set by :func:`expect_graph`; 0 outside one
_expected = [0]


@contextmanager
def expect_graph(steps: int) -> Iterator[None]:
    """Within: batches belong to a command that runs about ``steps`` controller steps of one
    graph in all (``optimize``: hundreds of batches), so ``auto`` weighs the graph kernel's
    compile against that total, not one batch (a design kernel still against its batch)."""
    prev = _expected[0]
    _expected[0] = max(prev, steps)
    try:
        yield
    finally:
        _expected[0] = prev


def _key(src: str) -> str:
    """The module's name key: the sha256 of its source, memoised per source (a str caches
    its own hash, so a batch asking again for the same module costs a dict lookup, not a
    hash of its ~100 kB)."""
    key = _keys.get(src)
    if key is None:
        if len(_keys) > 512:  # an optimisation's designs: keep the memo bounded
            _keys.clear()
        key = _keys[src] = hashlib.sha256(src.encode()).hexdigest()[:24]
    return key


_keys: dict[str, str] = {}


def cached(src: str) -> bool:
    """Whether a kernel module's source is loaded, or in the kernel cache with numba's
    machine code."""
    key = _key(src)
    if key in _loaded:
        return True
    from ..fileio import cache_dir

    d = cache_dir("kernels")
    if d is None:
        return False
    name = f"fxpb_kernel_{key}"
    if not (d / f"{name}.py").is_file():
        return False
    nb = os.environ.get("NUMBA_CACHE_DIR")  # numba's index files live there when it is set
    if nb:
        return any(Path(nb).rglob(f"{name}.*.nbi"))
    return any((d / "__pycache__").glob(f"{name}.*.nbi"))


#: the graph kernel's module source per program (id → (program, source)): ``auto`` asks for
#: it on every batch of several designs (an optimisation round: thousands of batches)
_graph_src: dict[tuple[int, bool], tuple[Program, str]] = {}
#: the design kernel's module source per (program, table, constants) — keyed by the values
#: (int64 bytes, or the Python integers' repr): generating it costs ~2 ms, 14 ns per step of
#: a 140 k-step run
_design_src: dict[tuple[int, bytes, bytes], tuple[Program, str]] = {}


_NO_FIXED = np.zeros((0, len(PIns)), dtype=np.int64)


def _sources(prog: Program, ctl: Any | None, kind: str, low: Lowered | None) -> str:
    """The kernel module's source of a batch (graph kind for several designs; ``low``: the
    batch's fixed-point program, None for the float reference)."""
    fixed = _NO_FIXED if low is None else low.instructions
    if kind == "graph" or ctl is None or not one_design(ctl):
        gkey = (id(prog), low is None)
        hit = _graph_src.get(gkey)
        if hit is None or hit[0] is not prog:
            hit = (prog, module_source(step_sources(prog, fixed), registers_source(prog)))
            _graph_src[gkey] = hit
        return hit[1]
    assert low is not None
    T, V0 = np.asarray(ctl.T[0]), np.asarray(ctl.V0[0])
    if T.dtype == object or V0.dtype == object:  # Python integers: their values, not the
        key = (id(prog), repr(T.tolist()).encode(), repr(V0.tolist()).encode())  # addresses
    else:
        key = (id(prog), T.tobytes(), V0.tobytes())
    hit = _design_src.get(key)
    if hit is None or hit[0] is not prog:
        consts = {int(s): int(ctl.V0[0, s]) for s in (*prog.const_slots, *low.lit_slots)}
        hit = (prog, module_source(step_sources(prog, fixed, T, consts),
                                   registers_source(prog)))
        if len(_design_src) > 256:  # an optimisation's designs: keep the memo bounded
            _design_src.clear()
        _design_src[key] = hit
    return hit[1]


def kernel(prog: Program, ctl: Any | None = None, kind: str | None = None,
           pure: bool = False, steps: int = 0, low: Lowered | None = None) -> ModuleType:
    """The engine module for a batch of one graph: :mod:`.vm` itself (``table``; ``pure``:
    :func:`.vm.pure`), the graph kernel, or (``design``, with ``ctl`` holding one fixed-point
    design in every row) that design's kernel; a batch of several designs gets the graph
    kernel. ``pure``: the kernel's source as plain Python on Python integers.

    ``auto``: on the exact path the design kernel; on int64, for a fixed-point batch
    (``ctl``) of ``steps`` controller steps in all, the design kernel (one design) or the
    graph kernel when it is already compiled in the kernel cache or the batch — for the graph
    kernel, the command (:func:`expect_graph`) — is long enough to pay its compile
    (:data:`COMPILE_S`, :data:`SAVING_S`), else the interpreter. The float reference stays on
    the interpreter."""
    kind = kind or kernel_kind()
    if kind == "auto":
        if pure:
            kind = "design"
        else:
            kind = "table"
            one = ctl is not None and one_design(ctl)
            for k in (("design", "graph") if one else ("graph",)) if ctl is not None else ():
                total = max(steps, _expected[0]) if k == "graph" else steps
                if total * SAVING_S[k] > COMPILE_S[k] or cached(_sources(prog, ctl, k, low)):
                    kind = k
                    break
    src = table_source() if kind == "table" else _sources(prog, ctl, kind, low)
    return pure_source(src) if pure else load_source(src)
