"""Compiled kernels: the controller's step as straight-line code, one more spelling of the
netlist's primitive steps beside C and the HDL.

The table interpreter (:mod:`.vm`) dispatches on an opcode and reads every operand slot and
every quantization step from tables, per cell and per step. A kernel is the source of
:mod:`.vm` with its two step functions replaced by generated ones: one statement list per
cell, no dispatch, the slots as literals. Two kinds:

* **graph** kernels (``FXPB_KERNEL=graph``): the cells' operations, slots and flags are
  literals, the fixed-point steps (alignment shifts, bias, shift, range, wrap or saturate)
  are still read from the per-cell table ``T[b, j, :]`` at a literal row — so one kernel
  serves every design, parameter set and scenario of one graph, like the interpreter: a
  sweep or an optimisation round compiles nothing new;
* **design** kernels (``FXPB_KERNEL=design``): also every step and every constant folded as
  an immediate (branches of modes the design does not use left out) — one kernel per design.

On the exact path (intermediates above 62 bits) a kernel's source runs as plain Python on
Python integers, compiling nothing. ``FXPB_KERNEL=auto`` (the default) takes the table
interpreter on the int64 path (no compilation: one numba compilation serves every graph and
design) and the design kernel on the exact path (measured in bench/bench.py, section 7).

The float reference's step is specialised by the graph in both (its only table column, the
output codes' rounding, is the graph's).

A kernel's source is written once to ``$XDG_CACHE_HOME/fxp-bilateral/kernels/`` under the
SHA-256 of its text and imported from there, so numba's own cache (``cache=True``) keeps the
machine code beside it: a kernel compiles once per machine.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from . import vm
from .program import Program
from .vm import Code, Col, Ins

__all__ = ["KERNELS", "kernel", "kernel_kind", "step_sources"]

#: the kinds of engine ``FXPB_KERNEL`` chooses from (module doc)
KERNELS = ("auto", "table", "graph", "design")
DEFAULT_KERNEL = "auto"

_CMP = {Code.LT: "<", Code.LE: "<=", Code.GT: ">", Code.GE: ">=", Code.EQ: "==", Code.NE: "!="}


def kernel_kind() -> str:
    """``FXPB_KERNEL`` (default :data:`DEFAULT_KERNEL`); an unknown value is an error."""
    k = os.environ.get("FXPB_KERNEL", DEFAULT_KERNEL)
    if k not in KERNELS:
        from ..errors import UserError

        raise UserError(f"FXPB_KERNEL={k!r}: choose one of {', '.join(KERNELS)}")
    return k


class _Fixed:
    """Emits the bit-accurate step of one cell (graph kind: steps read from T; design kind:
    steps and constants as literals)."""

    def __init__(self, T: np.ndarray | None, consts: dict[int, int]) -> None:
        self.T = T  # one design's (n_rows, N_COLS) table, or None: read T[b, j, col]
        self.consts = consts  # constant slot -> raw (design kind)

    def col(self, j: int, c: Col) -> str:
        return f"T[b, {j}, {int(c)}]" if self.T is None else str(int(self.T[j, c]))

    def slot(self, s: int) -> str:
        return f"({self.consts[s]})" if s in self.consts else f"v{s}"

    def shifted(self, s: int, j: int, c: Col) -> str:
        if self.T is not None and int(self.T[j, c]) == 0:
            return self.slot(s)
        return f"({self.slot(s)} << {self.col(j, c)})"

    def cell(self, r: np.ndarray) -> list[str]:
        op, d, a, b, c, j = (int(r[i]) for i in (Ins.OP, Ins.DST, Ins.A, Ins.B, Ins.C, Ins.ROW))
        A, B = self.slot(a), self.slot(b)
        if op == Code.PRIME:
            return ["if k == 0:", f"    v{d} = {A}"]
        if op in _CMP:
            return [f"v{d} = 1 if {self.shifted(a, j, Col.SA)} {_CMP[Code(op)]} "
                    f"{self.shifted(b, j, Col.SB)} else 0"]
        if op == Code.AND:
            return [f"v{d} = 1 if ({A} != 0 and {B} != 0) else 0"]
        if op == Code.OR:
            return [f"v{d} = 1 if ({A} != 0 or {B} != 0) else 0"]
        if op == Code.NOT:
            return [f"v{d} = 1 - {A}"]
        out = self.operation(r, op, a, b, c, j)
        return out + self.quantize(r, j) + [f"v{d} = t"]

    def operation(self, r: np.ndarray, op: int, a: int, b: int, c: int, j: int) -> list[str]:
        A, B = self.slot(a), self.slot(b)
        sa, sb = self.shifted(a, j, Col.SA), self.shifted(b, j, Col.SB)
        if op == Code.MUL:
            return [f"t = {A} * {B}"]
        if op == Code.ADD:
            return [f"t = {sa} + {sb}"]
        if op == Code.SUB:
            return [f"t = {sa} - {sb}"]
        if op == Code.NEG:
            return [f"t = -{A}"]
        if op == Code.ABS:
            return [f"t = {A}", "if t < 0:", "    t = -t"]
        if op in (Code.MIN, Code.MAX):
            pick = "x if x < y else y" if op == Code.MIN else "y if x < y else x"
            return [f"x = {sa}", f"y = {sb}", f"t = {pick}"]
        if op == Code.CLAMP:
            return [f"t = {sa}", f"lim = {sb}", "if t > lim:", "    t = lim", "    sat = 1",
                    "elif t < -lim:", "    t = -lim", "    sat = 1"]
        if op == Code.SELECT:
            return [f"if {A} != 0:", f"    t = {sb}", "else:",
                    f"    t = {self.shifted(c, j, Col.SC)}"]
        # TVAL, TDELTA, TFRAC: the grid point and fraction of the aligned index (exact.py)
        n, tab = int(r[Ins.N]), int(r[Ins.TAB])
        tf, tl = self.col(j, Col.TF), self.col(j, Col.TL)
        out = [f"t = {sa}", "if t < 0:", "    t = t - t", f"elif t > {tl}:",
               f"    t = (t - t) + {tl}", f"g = t >> {tf}", f"if g > {n - 2}:",
               f"    g = (g - g) + {n - 2}"]
        if op == Code.TVAL:
            return out + [f"t = ROM[b, {tab} + g]"]
        if op == Code.TDELTA:
            return out + [f"t = ROM[b, {tab + n} + g]"]
        return out + [f"t = t - (g << {tf})"]

    def quantize(self, r: np.ndarray, j: int) -> list[str]:
        """AddBias, ShiftRight / ShiftLeft, CheckRange and Saturate / Wrap (netlist/steps.py)."""
        fl = int(r[Ins.FLAG])
        flag = [f"OC[b, {fl}] += 1", f"if OF[b, {fl}] < 0:", f"    OF[b, {fl}] = k"]
        if self.T is None:
            return ([f"sh = T[b, {j}, {int(Col.SH)}]", "if sh > 0:",
                     f"    if T[b, {j}, {int(Col.ODD)}] != 0:",
                     f"        t = t + T[b, {j}, {int(Col.BIAS)}] + ((t >> sh) & 1)",
                     "    else:", f"        t = t + T[b, {j}, {int(Col.BIAS)}]",
                     "    t = t >> sh", "elif sh < 0:", "    t = t << (-sh)",
                     f"if T[b, {j}, {int(Col.CHECK)}] != 0:",
                     f"    lo = T[b, {j}, {int(Col.LO)}]", f"    hi = T[b, {j}, {int(Col.HI)}]",
                     "    if t > hi or t < lo:"]
                    + ["        " + x for x in flag]
                    + [f"        if T[b, {j}, {int(Col.WRAP)}] == 0:",
                       "            t = hi if t > hi else lo", "        else:",
                       "            t = ((t - lo) & (hi - lo)) + lo"])
        T = self.T
        sh, out = int(T[j, Col.SH]), []
        if sh > 0:
            odd = f" + ((t >> {sh}) & 1)" if int(T[j, Col.ODD]) else ""
            bias = int(T[j, Col.BIAS])
            if bias or odd:
                out.append(f"t = t + {bias}{odd}")
            out.append(f"t = t >> {sh}")
        elif sh < 0:
            out.append(f"t = t << {-sh}")
        if int(T[j, Col.CHECK]):
            lo, hi = int(T[j, Col.LO]), int(T[j, Col.HI])
            fit = ([f"    t = ((t - ({lo})) & {hi - lo}) + ({lo})"] if int(T[j, Col.WRAP])
                   else [f"    t = {hi} if t > {hi} else {lo}"])
            out += [f"if t > {hi} or t < {lo}:"] + ["    " + x for x in flag] + fit
        return out


def _float_cell(r: np.ndarray, FT: np.ndarray) -> list[str]:
    """The float reference's step of one cell (vm._step_float, specialised)."""
    op, d, a, b, c, j = (int(r[i]) for i in (Ins.OP, Ins.DST, Ins.A, Ins.B, Ins.C, Ins.ROW))
    A, B, C = f"v{a}", f"v{b}", f"v{c}"
    if op == Code.PRIME:
        return ["if k == 0:", f"    v{d} = {A}"]
    ops = {Code.MUL: f"t = {A} * {B}", Code.ADD: f"t = {A} + {B}", Code.SUB: f"t = {A} - {B}",
           Code.NEG: f"t = -{A}", Code.NOT: f"t = 1.0 - {A}",
           Code.AND: f"t = 1.0 if ({A} != 0.0 and {B} != 0.0) else 0.0",
           Code.OR: f"t = 1.0 if ({A} != 0.0 or {B} != 0.0) else 0.0",
           Code.SELECT: f"t = {B} if {A} != 0.0 else {C}"}
    if op in ops:
        out = [ops[Code(op)]]
    elif op in _CMP:
        out = [f"t = 1.0 if {A} {_CMP[Code(op)]} {B} else 0.0"]
    elif op == Code.CLAMP:
        out = [f"t = {A}", f"c = {B}", "if t > c:", "    t = c", "    sat = 1",
               "elif t < -c:", "    t = -c", "    sat = 1"]
    elif op == Code.ABS:
        out = [f"t = {A}", "if t < 0.0:", "    t = -t"]
    elif op == Code.MIN:
        out = [f"t = {A} if {A} < {B} else {B}"]
    elif op == Code.MAX:
        out = [f"t = {A} if {A} > {B} else {B}"]
    else:  # table reads, the index in grid units
        n, tab = int(r[Ins.N]), int(r[Ins.TAB])
        out = [f"a = {A}", f"tc = 0.0 if a < 0.0 else ({n - 1}.0 if a > {n - 1}.0 else a)",
               "g = int(math.floor(tc))", f"if g > {n - 2}:", f"    g = {n - 2}"]
        out.append({Code.TVAL: f"t = ROM[b, {tab} + g]",
                    Code.TDELTA: f"t = ROM[b, {tab + n} + g]"}.get(Code(op), "t = tc - g"))
    if int(FT[j, Col.FQ]) == 1:
        lo, hi = int(FT[j, Col.LO]), int(FT[j, Col.HI])
        out += ["t = math.floor(t + 0.5)", f"if t > {hi}:", f"    t = {hi}.0",
                f"elif t < {lo}:", f"    t = {lo}.0"]
    return out + [f"v{d} = t"]


#: operand slots each opcode reads (A, B, C)
_ARITY = {Code.NEG: 1, Code.ABS: 1, Code.NOT: 1, Code.PRIME: 1, Code.SELECT: 3}


def _slots(prog: Program) -> tuple[list[int], list[int]]:
    """The slots a step reads before writing them (inputs, registers, constants: loaded into
    locals first) and the slots it writes (stored back at its end), in order."""
    read: list[int] = []
    written: set[int] = set()
    order: list[int] = []
    for r in prog.instructions:
        op = Code(int(r[Ins.OP]))
        for s in [int(r[i]) for i in (Ins.A, Ins.B, Ins.C)][:_ARITY.get(op, 2)]:
            if s not in written and s not in read:
                read.append(s)
        d = int(r[Ins.DST])
        if op == Code.PRIME and d not in read:
            read.append(d)  # a primed register keeps its value after the first step
        if d not in written:
            written.add(d)
            order.append(d)
    return read, order


def step_sources(prog: Program, T: np.ndarray | None = None,
                 consts: dict[int, int] | None = None) -> str:
    """The two generated step functions (fixed, float) of a program: the graph kind when
    ``T`` is None, else the design kind of that table and those constants (slot -> raw)."""
    from .program import float_table

    fx = _Fixed(T, consts or {})
    FT = float_table(prog.graph)
    body_fixed: list[str] = []
    body_float: list[str] = []
    names = [n.name for n in prog.graph]
    for r in prog.instructions:
        op, node = Code(int(r[Ins.OP])), names[int(r[Ins.DST])]
        body_fixed += [f"# {node} ({op.name.lower()})"] + fx.cell(r)
        body_float += [f"# {node} ({op.name.lower()})"] + _float_cell(r, FT)
    read, written = _slots(prog)
    load_fixed = [f"v{x} = V[{x}]" for x in read if x not in fx.consts]
    load_float = [f"v{x} = V[{x}]" for x in read]
    store = [f"V[{x}] = v{x}" for x in written]
    head = ["@_jit", "def _step_fixed(prog, ctl, b, V, k, acc):",
            '    """One controller step, bit-accurate (generated, kernel.py): the values in',
            '    locals, loaded first and stored back at the end."""',
            "    T = ctl.T", "    ROM = ctl.ROM", "    OC = acc.OC", "    OF = acc.OF",
            "    sat = 0"]
    mid = ["    return sat", "", "", "@_jit", "def _step_float(prog, ctl, b, V, k):",
           '    """One controller step in float64 (generated, kernel.py)."""',
           "    ROM = ctl.ROM", "    sat = 0"]
    tail = ["    return sat", "", ""]
    return "\n".join(head + ["    " + x for x in load_fixed + body_fixed + store] + mid
                     + ["    " + x for x in load_float + body_float + store] + tail)


_START, _END = "@_jit\ndef _step_fixed(", "@_jit\ndef _registers("
_loaded: dict[str, ModuleType] = {}
_lock = threading.RLock()


@cache
def _vm_parts() -> tuple[str, str]:
    """:mod:`.vm`'s source before and after its step functions (read once per process)."""
    src = Path(vm.__file__).read_text(encoding="utf-8")
    i, j = src.index(_START), src.index(_END)
    return src[:i], src[j:]


def module_source(steps: str) -> str:
    """The source of :mod:`.vm` with its step functions replaced by ``steps``."""
    head, tail = _vm_parts()
    return head + steps + tail


def _kernel_dir() -> Path:
    from ..targets.yosys import cache_dir

    d = cache_dir("kernels")
    if d is None:  # FXPB_NO_CACHE: a folder of this process
        d = Path(tempfile.mkdtemp(prefix="fxpb-kernels-"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def load_source(src: str) -> ModuleType:
    """Import a kernel module's source from the kernel cache (written once, atomically)."""
    key = hashlib.sha256(src.encode()).hexdigest()[:24]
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
    intermediates above 62 bits, like :func:`.vm.pure`): no compilation."""
    key = hashlib.sha256(src.encode()).hexdigest()[:24]
    if key not in _pure_loaded:
        mod = ModuleType(f"fxpb_kernel_pure_{key}")
        mod.__dict__["_PURE"] = True
        exec(compile(src, f"<fxpb kernel {key}>", "exec"), mod.__dict__)  # noqa: S102
        _pure_loaded[key] = mod
    return _pure_loaded[key]


def kernel(prog: Program, ctl: Any | None = None, kind: str | None = None,
           pure: bool = False) -> ModuleType:
    """The engine module for a batch of one graph: :mod:`.vm` itself (``table``; ``pure``:
    :func:`.vm.pure`), the graph kernel, or (``design``, with ``ctl`` holding one fixed-point
    design in every row) that design's kernel; a batch of several designs gets the graph
    kernel. ``pure``: the kernel's source as plain Python on Python integers."""
    kind = kind or kernel_kind()
    if kind == "auto":  # int64: the interpreter (no compile); exact: the design kernel
        kind = "design" if pure else "table"
    if kind == "table":
        return vm.pure() if pure else vm
    if kind == "graph" or ctl is None or not one_design(ctl):
        src = module_source(step_sources(prog))
    else:
        T = np.asarray(ctl.T[0])
        consts = {int(s): int(ctl.V0[0, s]) for s in prog.const_slots}
        src = module_source(step_sources(prog, T, consts))
    return pure_source(src) if pure else load_source(src)
