"""The design report: every node's type, modes, range and overflow margin; constants and
their quantization errors; products and their DSP48E mapping (``fxp-bilateral design``,
``design.txt``, ``design.json``; keys in docs/reference.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..fixedpoint.design import Design
from ..model.graph import Op
from ..netlist.csd import shift_add_of
from ..netlist.dsp import DSP48E_BUDGET, dsp48e_total, products, shift_adds
from ..netlist.lowering import lower
from ..netlist.schedule import schedule
from ..netlist.share import shared_schedule
from ..textable import table

if TYPE_CHECKING:
    from ..pipeline import Pipeline


def margin_bits(d: Design, name: str, lo: float, hi: float) -> float | None:
    """log2 of (type limit / observed magnitude): bits of headroom before overflow."""
    t = d.fx(name)
    mag = max(abs(lo), abs(hi))
    if mag == 0:
        return None
    lim = float(t.max_value) if hi >= -lo else -float(t.min_value)
    return math.log2(lim / mag) if lim > 0 else -math.inf


def _margin(m: float | None) -> float | None:
    return None if m is None else round(m, 3)


@dataclass(frozen=True)
class NodeRow:
    """One node that is not a register (a register holds its source's type)."""

    name: str
    op: str
    group: str
    type: str  #: LabVIEW notation
    ap_type: str  #: the Xilinx ap_fixed type
    round: str | None  #: None for nodes that do not quantize (inputs, constants)
    overflow: str | None
    float_range: tuple[float, float] | None  #: None for constants
    margin_bits: float | None
    fixed_range: tuple[float, float] | None
    fixed_margin_bits: float | None
    overflow_count: int | None  #: None where not counted (constants, inputs, no fixed runs)
    doc: str

    def to_json(self) -> dict[str, Any]:
        row: dict[str, Any] = {"name": self.name, "op": self.op, "group": self.group,
                               "type": self.type, "ap_type": self.ap_type}
        if self.round is not None:
            row["round"], row["overflow"] = self.round, self.overflow
        if self.float_range is not None:
            row["float_range"] = list(self.float_range)
            row["margin_bits"] = self.margin_bits
        if self.fixed_range is not None:
            row["fixed_range"] = list(self.fixed_range)
            row["fixed_margin_bits"] = self.fixed_margin_bits
        if self.overflow_count is not None:
            row["overflow_count"] = self.overflow_count
        row["doc"] = self.doc
        return row


@dataclass(frozen=True)
class ConstRow:
    """A constant, or a look-up table's entries (``entries``: their count; ``value``,
    ``quantized``: the entry of largest magnitude; the errors: the largest)."""

    name: str
    value: float  #: exact
    type: str
    raw: int | tuple[int, ...]  #: the quantized word (a table: every entry's)
    quantized: float  #: raw · LSB
    abs_error: float
    rel_error: float  #: quantized / value − 1
    entries: int | None = None  #: a table's entry count (None: a constant)
    axis: int | None = None  #: a per-axis constant: the axis of this row (None: every axis)

    def to_json(self) -> dict[str, Any]:
        out = dict(self.__dict__)
        if self.axis is None:
            del out["axis"]
        if self.entries is None:
            del out["entries"]
        else:
            out["raw"] = list(self.raw)  # type: ignore[arg-type]
        return out


@dataclass(frozen=True)
class ProductRow:
    node: str
    a: str
    b: str
    width_a: int  #: bits the multiplier needs for operand a
    width_b: int
    const_operand: bool  #: one operand is a constant
    dsp48e: int  #: 25x18 slices (0: a product by ±2^k, a shift, or a shift-add)
    fits_one_dsp48e: bool
    impl: str = "dsp48e"  #: dsp48e, shift-add ([hardware] const_mult) or logic (no multiplier)
    csd_digits: int | None = None  #: non-zero signed digits of the constant operand

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class DesignReport:
    """What ``fxp-bilateral design`` prints and ``design.json`` holds."""

    design_hash: str
    hdl_latency_cycles: int
    hdl_stages: int
    hdl_max_levels: int
    hdl_units: int  #: shared multiplier units the schedule uses (0: fully parallel)
    hdl_dsp48e: int
    engine: str  #: "int64" or "python-int"
    max_exact_bits: int
    dsp48e_total: int
    dsp48e_budget: int
    products_fitting_one_dsp48e: int
    products: tuple[ProductRow, ...]
    constants: tuple[ConstRow, ...]
    nodes: tuple[NodeRow, ...]
    overflow_count: int | None  #: all scenarios, fixed-point closed loop (None: not run)
    overflow_by_node: dict[str, int] | None
    const_mult: str = "dsp"  #: [hardware] const_mult: how the HDL multiplies by a constant

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            k: getattr(self, k) for k in (
                "design_hash", "hdl_latency_cycles", "hdl_stages", "hdl_max_levels",
                "hdl_units", "hdl_dsp48e", "engine", "max_exact_bits", "dsp48e_total",
                "dsp48e_budget", "products_fitting_one_dsp48e", "const_mult")}
        out["products"] = [p.to_json() for p in self.products]
        out["constants"] = [c.to_json() for c in self.constants]
        out["nodes"] = [n.to_json() for n in self.nodes]
        if self.overflow_count is not None:
            out["overflow_count"] = self.overflow_count
            out["overflow_by_node"] = dict(self.overflow_by_node or {})
        return out

    def text(self) -> str:
        return format_design(self)


def design_of(pipe: Pipeline, with_fixed: bool = True) -> DesignReport:
    """The design of a pipeline: types, modes, ranges and margins per node (float ranges,
    and the fixed-point closed loops' ranges and overflows when ``with_fixed``)."""
    d = pipe.design
    nl = lower(d)
    fr = pipe.float_ranges
    xr: dict[str, tuple[float, float]] = {}
    overflow_total = None
    by_node: dict[str, int] = {}
    if with_fixed:
        res = pipe.fixed_runs()
        xr = pipe.fixed_ranges
        overflow_total = 0
        for r in res:
            for n, c in zip(d.graph.quantized, r.overflow_counts, strict=True):
                if c:
                    by_node[n.name] = by_node.get(n.name, 0) + int(c)
                    overflow_total += int(c)
    nodes = []
    for n in d.graph:
        if n.op is Op.DELAY:
            continue
        if d.graph.is_boolean(n.name):  # one bit, no type, no range, no flag
            nodes.append(NodeRow(n.name, n.op.value, n.group, "Boolean", "ap_uint<1>", None,
                                 None, None, None, None, None, None, n.doc))
            continue
        t = d.types[n.name]
        source = n.op in (Op.CONST, Op.TABLE)
        rng = None if source else fr[n.name]
        fixed = xr.get(n.name) if not source else None
        nodes.append(NodeRow(
            n.name, n.op.value, n.group, str(t.fx), t.fx.ap_type(t.rnd, t.ovf),
            t.rnd.value if n.quantizes else None, t.ovf.value if n.quantizes else None,
            rng, None if rng is None else _margin(margin_bits(d, n.name, *rng)),
            None if fixed is None else (fixed[0], fixed[1]),
            None if fixed is None else _margin(margin_bits(d, n.name, *fixed)),
            by_node.get(n.name, 0) if n.quantizes and with_fixed else None, n.doc))
    consts = []
    for n in d.graph.consts:
        assert n.value is not None
        ft = d.fx(n.name)
        for k in range(len(n.axis_values or (0,))):  # a per-axis constant: a row per axis
            dk = d.at_axis(k) if n.axis_values else d
            err, rel = dk.const_error(n.name)
            raw = dk.const_raw[n.name]
            consts.append(ConstRow(n.name, dk.graph[n.name].value or 0.0, str(ft), raw,
                                   float(raw * ft.lsb), err, rel,
                                   axis=k if n.axis_values else None))
    for n in d.graph.tables:
        assert n.table is not None
        err, rel = d.const_error(n.name)
        ft, raws = d.fx(n.name), d.table_raw[n.name]
        top = max(range(len(raws)), key=lambda k: abs(raws[k]))
        consts.append(ConstRow(n.name, n.table[top], str(ft), raws, float(raws[top] * ft.lsb),
                               err, rel, len(raws)))
    hw = pipe.cfg.params.hardware
    prods = []
    for p in products(nl, hw.const_mult):
        sa = shift_add_of(nl, nl.cell(p.node))
        prods.append(ProductRow(p.node, p.a, p.b, p.wa, p.wb, p.const_operand, p.dsp48e,
                                p.fits_one, p.impl, None if sa is None else len(sa.digits)))
    sas = frozenset(shift_adds(nl, hw.const_mult))
    sched = (shared_schedule(nl, hw.dsp, hw.max_levels, pipe.target_options.period_cycles,
                             sas) if hw.dsp > 0 else schedule(nl, hw.max_levels, sas))
    return DesignReport(
        d.hash, sched.latency, sched.stages, sched.max_levels,
        len(sched.units) if sched.units is not None else 0,
        sched.dsp48e if sched.dsp48e is not None else dsp48e_total(nl, hw.const_mult),
        "int64" if nl.fits_int64 else "python-int", nl.max_work_bits,
        dsp48e_total(nl, hw.const_mult),
        DSP48E_BUDGET, sum(1 for p in prods if p.fits_one_dsp48e), tuple(prods),
        tuple(consts), tuple(nodes), overflow_total, by_node if with_fixed else None,
        hw.const_mult)


def design_report(pipe: Pipeline, with_fixed: bool = True) -> dict[str, Any]:
    """:func:`design_of` as its JSON (``design.json``)."""
    return design_of(pipe, with_fixed).to_json()


def format_design(rep: DesignReport) -> str:
    lines = [f"design {rep.design_hash}  engine {rep.engine}  widest exact intermediate "
             f"{rep.max_exact_bits} bits", ""]
    rows: list[tuple[str, ...]] = [
        ("node", "op", "type", "round/overflow", "float range", "margin", "ovf")]
    for n in rep.nodes:
        if n.op in ("const", "table"):
            continue
        rng = n.float_range
        rows.append((n.name, n.op, n.type, f"{n.round}/{n.overflow}" if n.round else "",
                     f"[{rng[0]:+.3e}, {rng[1]:+.3e}]" if rng else "",
                     "" if n.margin_bits is None else f"{n.margin_bits:.2f}b",
                     "" if n.overflow_count is None else str(n.overflow_count)))
    lines += table(rows, "lllllrr") + [""]
    rows = [("constant", "type", "value", "quantized", "rel err")]
    rows += [(c.name + ("" if c.axis is None else f" (axis {c.axis})"), c.type,
              f"{c.value:.8g}", f"{c.quantized:.8g}", f"{c.rel_error:.2e}")
             for c in rep.constants]
    lines += table(rows, "llrrr") + [""]
    rows = [("product", "operands", "widths", "CSD digits", "DSP48E", "")]
    for p in rep.products:
        note = ("(shift-add)" if p.impl == "shift-add" else
                {0: "(by ±2^k: a shift)", 1: ""}.get(p.dsp48e, "(> 25x18)"))
        rows.append((p.node, f"{p.a} x {p.b}", f"{p.width_a}x{p.width_b}",
                     "" if p.csd_digits is None else str(p.csd_digits), str(p.dsp48e), note))
    lines += table(rows, "llrrrl")
    lines.append(f"DSP48E total {rep.dsp48e_total} of {rep.dsp48e_budget} (Virtex-5 LX30); "
                 f"{rep.products_fitting_one_dsp48e} of {len(rep.products)} products fit "
                 "one DSP48E (25x18 signed) or none (a shift)")
    if rep.const_mult != "dsp":
        k = sum(1 for p in rep.products if p.impl == "shift-add")
        lines.append(f"const_mult = {rep.const_mult}: {k} product(s) by a constant as "
                     "shift-adds (no DSP48E)")
    arch = ("fully parallel" if not rep.hdl_units else
            f"{rep.hdl_units} shared multiplier unit(s), {rep.hdl_dsp48e} DSP48E")
    lines.append(f"HDL datapath ({arch}): latency {rep.hdl_latency_cycles} cycles, "
                 f"{rep.hdl_stages} stages of at most {rep.hdl_max_levels} logic levels")
    if rep.overflow_count is not None:
        s = f"overflows in the fixed-point closed loop of all scenarios: {rep.overflow_count}"
        if rep.overflow_by_node:
            s += " (" + ", ".join(f"{k} {v}" for k, v in rep.overflow_by_node.items()) + ")"
        lines.append(s)
    return "\n".join(lines)
