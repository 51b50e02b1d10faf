"""Emit the controller step as Python statements, for the compiled simulation kernels.

Two dialects read the same graph: ``float`` (float64, SPEC §2 reference) and ``fixed``
(exact integers, SPEC §5: each node's exact result, then round, then overflow). In the fixed
dialect every quantized node ``j`` reads its per-design parameters from locals loaded once per
run (``sa{j}, sb{j}``: operand alignment shifts; ``sh{j}``: rounding shift; ``lo{j}, hi{j}``:
raw range; ``rm{j}``, ``om{j}``: rounding and overflow modes), so one compiled kernel serves a
whole batch of different designs.
"""

from __future__ import annotations

from dataclasses import dataclass

from .graph import Graph, Node, Op

#: fields of the per-node fixed-point parameter table, in order
TYPE_FIELDS = ("sa", "sb", "sh", "lo", "hi", "rm", "om")


def var(name: str) -> str:
    return f"n_{name}"


@dataclass(frozen=True)
class StepCode:
    """Finished code fragments the kernel template lays out."""

    load_consts: list[str]  #: once per run: constants into locals
    load_types: list[str]  #: once per run (fixed): per-node type parameters into locals
    init_state: list[str]  #: once per run: registers reset to 0
    body: list[str]  #: once per step: the controller, inputs code_m/code_s → outputs
    update: list[str]  #: end of step: registers take their sources' values
    ranges: list[str]  #: optional, per step: min/max of every node
    n_nodes: int
    n_quantized: int


def emit_step(graph: Graph, dialect: str) -> StepCode:
    if dialect not in ("float", "fixed"):
        raise ValueError(dialect)
    fixed = dialect == "fixed"
    zero = "0" if fixed else "0.0"
    qidx = {n.name: j for j, n in enumerate(graph.quantized)}
    load_consts = [f"{var(n.name)} = C[b, {i}]" for i, n in enumerate(graph.consts)]
    load_types: list[str] = []
    if fixed:
        for j in range(len(qidx)):
            fields = ", ".join(f"{f}{j}" for f in TYPE_FIELDS)
            load_types.append(f"{fields} = " + ", ".join(
                f"T[b, {j}, {i}]" for i in range(len(TYPE_FIELDS))))
    init_state = [f"{var(n.name)} = {zero}" for n in graph.delays]
    body: list[str] = []
    for n in graph:
        body += _emit_node(n, qidx.get(n.name, -1), fixed)
    update = [f"{var(n.name)} = {var(n.args[0])}" for n in graph.delays]
    ranges = []
    for i, n in enumerate(graph):
        v = var(n.name)
        ranges += [f"if {v} < R[b, {i}, 0]:", f"    R[b, {i}, 0] = {v}",
                   f"if {v} > R[b, {i}, 1]:", f"    R[b, {i}, 1] = {v}"]
    return StepCode(load_consts, load_types, init_state, body, update, ranges,
                    len(graph), len(qidx))


def _emit_node(n: Node, j: int, fixed: bool) -> list[str]:
    v = var(n.name)
    a = [var(x) for x in n.args]
    if n.op is Op.INPUT:
        src = n.name  # code_m / code_s are locals of the kernel
        return [f"{v} = {src}" if fixed else f"{v} = float({src})"]
    if n.op is Op.CONST:
        return []
    if n.op is Op.DELAY:
        if n.prime:
            return ["if k == 0:", f"    {v} = {a[0]}"]
        return []
    lines: list[str] = []
    if fixed:
        if n.op is Op.CLAMP:
            lines += [f"t = {a[0]} << sa{j}", f"L = {a[1]} << sb{j}",
                      "if t > L:", "    t = L", "    sat = 1",
                      "elif t < -L:", "    t = -L", "    sat = 1"]
        elif n.op is Op.NEG:
            lines.append(f"t = -{a[0]}")
        elif n.op is Op.MUL:
            lines.append(f"t = {a[0]} * {a[1]}")
        else:
            sign = "+" if n.op is Op.ADD else "-"
            lines.append(f"t = ({a[0]} << sa{j}) {sign} ({a[1]} << sb{j})")
        lines += [f"{v}, o = _q(t, sh{j}, lo{j}, hi{j}, rm{j}, om{j})",
                  "if o:", f"    OC[b, {j}] += 1",
                  f"    if OF[b, {j}] < 0:", f"        OF[b, {j}] = k"]
        return lines
    if n.op is Op.CLAMP:
        lines += [f"{v} = {a[0]}", f"if {v} > {a[1]}:", f"    {v} = {a[1]}", "    sat = 1",
                  f"elif {v} < -{a[1]}:", f"    {v} = -{a[1]}", "    sat = 1"]
    elif n.op is Op.NEG:
        lines.append(f"{v} = -{a[0]}")
    else:
        sym = {Op.ADD: "+", Op.SUB: "-", Op.MUL: "*"}[n.op]
        lines.append(f"{v} = {a[0]} {sym} {a[1]}")
    if n.io is not None and n.io.float_quantize:
        # SPEC §2 step 9: the float reference rounds half up and saturates to the code range
        lo, hi = -(2 ** (n.io.bits - 1)), 2 ** (n.io.bits - 1) - 1
        lines += [f"{v} = np.floor({v} + 0.5)",
                  f"if {v} > {hi}.0:", f"    {v} = {hi}.0",
                  f"elif {v} < {lo}.0:", f"    {v} = {lo}.0"]
    return lines
