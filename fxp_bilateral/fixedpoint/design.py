"""A fixed-point design: the controller graph with a type on every node.

The ``[types]`` table of a config assigns the types:

* ``[types.default]``: ``wl`` (data nodes), ``const_wl`` (constants), ``round``, ``overflow``,
  ``margin_bits`` (headroom added to ranges when IWL is derived automatically);
* ``[types.groups]`` and ``[types.nodes]``: a group or node name → a type string
  (``"<±25,3>"``, any notation of docs/reference.md) or an inline table ``{type, round, overflow}``;
  ``{wl = N}`` without a type asks for a derived IWL with that word length.

Precedence: node, then group, then default. A node without an explicit type gets its IWL
from its value (constants) or from the float ranges of the scenarios plus ``margin_bits``
plus the margin. Constants are quantized once, round-half-even. I/O nodes keep their
formats: ADC codes ⟨±adc_bits,adc_bits⟩ in, DAC codes ⟨±dac_bits,dac_bits⟩ out.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from typing import Any

from ..errors import UserError
from ..model.axes import at_axis
from ..model.graph import Graph, Op
from .fxtype import FxType, Overflow, Round, parse_type, quantize_fraction


@dataclass(frozen=True)
class NodeType:
    """A node's fixed-point type and its rounding and overflow modes."""

    fx: FxType
    rnd: Round = Round.HALF_EVEN
    ovf: Overflow = Overflow.SATURATE

    def __str__(self) -> str:
        return f"{self.fx} {self.rnd.value}/{self.ovf.value}"


@dataclass(frozen=True)
class TypeSpec:
    """A parsed entry of the [types] table (any field may be left to a lower level)."""

    fx: FxType | None = None
    wl: int | None = None
    rnd: Round | None = None
    ovf: Overflow | None = None


@dataclass(frozen=True)
class TypesConfig:
    default_wl: int = 25
    const_wl: int = 18
    rnd: Round = Round.HALF_EVEN
    ovf: Overflow = Overflow.SATURATE
    margin_bits: int = 1
    groups: Mapping[str, TypeSpec] = field(default_factory=dict)
    nodes: Mapping[str, TypeSpec] = field(default_factory=dict)


def _int_in(src: str, key: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise UserError(f"{src}: {key} = {v!r} is invalid; give an integer in {lo}..{hi}")
    return v


def _mode(src: str, key: str, v: Any, cls: type[Round] | type[Overflow]) -> Any:
    try:
        return cls.parse(v)
    except UserError as e:
        raise UserError(f"{src}: {key}: {e}") from None


def _spec(src: str, key: str, v: Any) -> TypeSpec:
    if isinstance(v, str):
        try:
            return TypeSpec(fx=parse_type(v))
        except UserError as e:
            raise UserError(f"{src}: {key}: {e}") from None
    if not isinstance(v, dict):
        raise UserError(f"{src}: {key} must be a type string like \"<±25,3>\" or a table "
                        "{type, round, overflow}")
    allowed = ("type", "wl", "round", "overflow")
    for k in v:
        if k not in allowed:
            raise UserError(f"{src}: unknown key '{k}' in {key}; valid keys: "
                            f"{', '.join(allowed)}")
    fx = None
    if "type" in v:
        if not isinstance(v["type"], str):
            raise UserError(f"{src}: {key}.type must be a type string like \"<±25,3>\"")
        try:
            fx = parse_type(v["type"])
        except UserError as e:
            raise UserError(f"{src}: {key}.type: {e}") from None
    wl = _int_in(src, f"{key}.wl", v["wl"], 1, 64) if "wl" in v else None
    if fx is not None and wl is not None and wl != fx.wl:
        raise UserError(f"{src}: {key} gives both type {fx} and wl = {wl}; give one")
    rnd = _mode(src, f"{key}.round", v["round"], Round) if "round" in v else None
    ovf = _mode(src, f"{key}.overflow", v["overflow"], Overflow) if "overflow" in v else None
    return TypeSpec(fx=fx, wl=wl, rnd=rnd, ovf=ovf)


def parse_types_table(table: Mapping[str, Any], graph: Graph, src: str) -> TypesConfig:
    """Validate the [types] table against the graph's node and group names."""
    for k in table:
        if k not in ("default", "groups", "nodes"):
            raise UserError(f"{src}: unknown table [types.{k}]; valid: default, groups, nodes")
    d = table.get("default", {})
    if not isinstance(d, dict):
        raise UserError(f"{src}: [types.default] must be a table")
    allowed = ("wl", "const_wl", "round", "overflow", "margin_bits")
    for k in d:
        if k not in allowed:
            raise UserError(f"{src}: unknown key '{k}' in [types.default]; valid keys: "
                            f"{', '.join(allowed)}")
    groups_known = sorted({n.group for n in graph if n.group})
    names_known = [n.name for n in graph
                   if n.op is not Op.DELAY and not graph.is_boolean(n.name)]
    out_groups: dict[str, TypeSpec] = {}
    out_nodes: dict[str, TypeSpec] = {}
    for sub, known, out in (("groups", groups_known, out_groups),
                            ("nodes", names_known, out_nodes)):
        t = table.get(sub, {})
        if not isinstance(t, dict):
            raise UserError(f"{src}: [types.{sub}] must be a table")
        for name, v in t.items():
            if name not in known:
                delay = sub == "nodes" and name in [n.name for n in graph.delays]
                boolean = sub == "nodes" and name in [n.name for n in graph] and \
                    graph.is_boolean(name)
                hint = (f"'{name}' is a register and holds its source's type; type "
                        f"'{graph.type_owner(name)}' instead" if delay and not boolean else
                        f"'{name}' is a Boolean (one bit, no fixed-point type)" if boolean
                        else f"valid names: {', '.join(known)}")
                raise UserError(f"{src}: unknown {sub[:-1]} '{name}' in [types.{sub}]; {hint}")
            out[name] = _spec(src, f"[types.{sub}].{name}", v)
    return TypesConfig(
        default_wl=_int_in(src, "[types.default].wl", d.get("wl", 25), 1, 64),
        const_wl=_int_in(src, "[types.default].const_wl", d.get("const_wl", 18), 1, 64),
        rnd=_mode(src, "[types.default].round", d.get("round", "half-even"), Round),
        ovf=_mode(src, "[types.default].overflow", d.get("overflow", "saturate"), Overflow),
        margin_bits=_int_in(src, "[types.default].margin_bits", d.get("margin_bits", 1), 0, 32),
        groups=out_groups, nodes=out_nodes)


def iwl_for(magnitude: float, signed: bool = True) -> int:
    """Smallest IWL whose range holds both +magnitude and −magnitude (LabVIEW's IWL counts
    the sign bit): the e with 2^(e−1) ≤ magnitude < 2^e, plus the sign bit. So +2^k gets
    IWL k + 2, and so does −2^k, one bit more than −2^k alone would need (the rule reads the
    magnitude, not the sign)."""
    if not math.isfinite(magnitude):
        raise ValueError("non-finite range")
    if magnitude <= 0:
        return 1 if signed else 0
    e = math.frexp(magnitude)[1]  # 2^(e-1) <= magnitude < 2^e
    return e + (1 if signed else 0)


@dataclass(frozen=True)
class Design:
    """The graph with a :class:`NodeType` on every non-register node: plain data.

    Registers (DELAY) hold their source's type. The bit-true netlist
    (:func:`fxp_bilateral.netlist.lowering.lower`) reads the types from here, and every engine
    and code generator reads the netlist.
    """

    graph: Graph
    types: Mapping[str, NodeType]
    name: str = "design"

    def __post_init__(self) -> None:
        for n in self.graph:
            if self.typed(n.name) and n.name not in self.types:
                raise ValueError(f"node {n.name} has no type")
        self._check_constants()

    def typed(self, name: str) -> bool:
        """Whether a node has a type of its own (not a register, not a Boolean)."""
        return self.graph[name].op is not Op.DELAY and not self.graph.is_boolean(name)

    # --- types ---------------------------------------------------------------------------
    def type_of(self, name: str) -> NodeType:
        return self.types[self.graph.type_owner(name)]

    def fx(self, name: str) -> FxType:
        return self.type_of(name).fx

    # --- constants -----------------------------------------------------------------------
    @cached_property
    def const_raw(self) -> dict[str, int]:
        """Raw integers of the constants: round-half-even, saturate."""
        out = {}
        for n in self.graph.consts:
            assert n.value is not None
            raw, _ = quantize_fraction(Fraction(n.value), self.fx(n.name), Round.HALF_EVEN,
                                       Overflow.SATURATE)
            out[n.name] = raw
        return out

    @cached_property
    def axis_const_raw(self) -> dict[str, tuple[int, ...]]:
        """Per-axis constants (:attr:`Graph.per_axis`): their raw integer on every axis."""
        return {n.name: tuple(quantize_fraction(Fraction(v), self.fx(n.name), Round.HALF_EVEN,
                                                Overflow.SATURATE)[0]
                              for v in n.axis_values or ())
                for n in self.graph.per_axis}

    def at_axis(self, k: int) -> Design:
        """This design on axis ``k`` of the device: the same types, every per-axis constant
        its value there (this design itself when none is per axis)."""
        if not self.graph.per_axis:
            return self
        return Design(at_axis(self.graph, k), self.types, self.name)

    @cached_property
    def table_raw(self) -> dict[str, tuple[int, ...]]:
        """Raw integers of the tables' entries: round-half-even, saturate (as constants)."""
        out = {}
        for n in self.graph.tables:
            assert n.table is not None
            t = self.fx(n.name)
            out[n.name] = tuple(quantize_fraction(Fraction(v), t, Round.HALF_EVEN,
                                                  Overflow.SATURATE)[0] for v in n.table)
        return out

    def const_error(self, name: str) -> tuple[float, float]:
        """(absolute, relative) quantization error of a constant; of a table or a per-axis
        constant: its entries' largest absolute error and the largest relative one."""
        n = self.graph[name]
        lsb = self.fx(name).lsb
        vals = n.table if n.table is not None else n.axis_values
        if vals is not None:  # a table, or a constant per axis: the largest errors
            raws = self.table_raw[name] if n.table is not None else self.axis_const_raw[name]
            errs = [float(Fraction(r) * lsb - Fraction(v))
                    for r, v in zip(raws, vals, strict=True)]
            rel = [e / v for e, v in zip(errs, vals, strict=True) if v]
            return max(errs, key=abs), max(rel, key=abs, default=0.0)
        assert n.value is not None
        q = Fraction(self.const_raw[name]) * lsb
        err = float(q - Fraction(n.value))
        return err, (err / n.value if n.value else 0.0)

    def _check_constants(self) -> None:
        for n in self.graph.tables:
            assert n.table is not None
            t = self.fx(n.name)
            for k, v in enumerate(n.table):
                if quantize_fraction(Fraction(v), t, Round.HALF_EVEN, Overflow.SATURATE)[1]:
                    raise UserError(
                        f"table {n.name}: entry {k} = {v:.6g} cannot be represented in {t} "
                        f"(range {float(t.min_value):.6g}..{float(t.max_value):.6g}); widen "
                        "its type in [types.nodes]")
        for n in self.graph.consts:
            assert n.value is not None
            t = self.fx(n.name)
            for k, v in enumerate(n.axis_values or (n.value,)):
                on = f" (axis {k})" if n.axis_values else ""
                raw, ovf = quantize_fraction(Fraction(v), t, Round.HALF_EVEN, Overflow.SATURATE)
                if ovf:
                    raise UserError(
                        f"constant {n.name} = {v:.6g}{on} cannot be represented in {t} "
                        f"(range {float(t.min_value):.6g}..{float(t.max_value):.6g}); "
                        "widen its type in [types.nodes]")
                if raw == 0 and v != 0:
                    raise UserError(
                        f"constant {n.name} = {v:.6g}{on} quantizes to 0 in {t}; give it more "
                        "fraction bits in [types.nodes]")

    # --- identity ---------------------------------------------------------------------------------
    def canonical(self) -> list[dict[str, Any]]:
        """Everything generated code depends on, node by node (for the design hash)."""
        rows = []
        for n in self.graph:
            row: dict[str, Any] = {"name": n.name, "op": n.op.value, "args": list(n.args)}
            if n.op is Op.DELAY:
                row["prime"] = n.prime
            elif self.typed(n.name):
                t = self.type_of(n.name)
                row["type"] = str(t.fx)
                if n.quantizes:
                    row["round"], row["overflow"] = t.rnd.value, t.ovf.value
            if n.op is Op.CONST:
                row["raw"] = (list(self.axis_const_raw[n.name]) if n.axis_values else
                              self.const_raw[n.name])
            if n.op is Op.TABLE:
                row["raw"] = list(self.table_raw[n.name])
            rows.append(row)
        return rows

    @cached_property
    def hash(self) -> str:
        blob = json.dumps(self.canonical(), sort_keys=True, ensure_ascii=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


RangeProvider = Callable[[], Mapping[str, tuple[float, float]]]


def resolve_design(graph: Graph, table: Mapping[str, Any], src: str,
                   float_ranges: RangeProvider | None = None, name: str = "design") -> Design:
    """Assign a type to every node from the [types] table (see module doc)."""
    tc = parse_types_table(table, graph, src)
    ranges: Mapping[str, tuple[float, float]] | None = None
    types: dict[str, NodeType] = {}
    for n in graph:
        if n.op is Op.DELAY or graph.is_boolean(n.name):
            continue
        spec = tc.nodes.get(n.name) or TypeSpec()
        gspec = tc.groups.get(n.group) or TypeSpec()
        fx = spec.fx or (gspec.fx if spec.wl is None else None)
        wl = spec.wl or gspec.wl
        rnd = spec.rnd or gspec.rnd or tc.rnd
        ovf = spec.ovf or gspec.ovf or tc.ovf
        if n.io is not None:
            io_t = FxType(True, n.io.bits, n.io.bits)
            if fx is not None and fx != io_t:
                raise UserError(f"{src}: node {n.name} is an I/O code with the fixed type "
                                f"{io_t}; give only its round/overflow modes")
            types[n.name] = NodeType(io_t, rnd, ovf)
            continue
        if n.op in (Op.CONST, Op.TABLE):
            if fx is None:
                w = wl or tc.const_wl
                vals = n.table if n.table is not None else n.axis_values
                fx = _table_type(vals, w) if vals else _const_type(n.value or 0.0, w)
            types[n.name] = NodeType(fx, Round.HALF_EVEN, Overflow.SATURATE)
            continue
        if fx is None:
            if ranges is None:
                if float_ranges is None:
                    raise UserError(f"{src}: node {n.name} has no explicit type and no ranges "
                                    "are available; give it a type")
                ranges = float_ranges()
            lo, hi = ranges[n.name]
            w = wl or tc.default_wl
            iwl = iwl_for(max(abs(lo), abs(hi))) + tc.margin_bits
            iwl = max(min(iwl, 128), -64)
            fx = _make_type(src, n.name, w, iwl)
        types[n.name] = NodeType(fx, rnd, ovf)
    return Design(graph, types, name=name)


def _make_type(src: str, name: str, wl: int, iwl: int) -> FxType:
    try:
        return FxType(True, wl, iwl)
    except ValueError as e:
        raise UserError(f"{src}: node {name}: {e}") from None


def _const_type(value: float, wl: int) -> FxType:
    """The most precise signed type of ``wl`` bits holding ``value``: IWL from its magnitude
    (:func:`iwl_for`). Below IWL −64 (magnitudes under 2^−66) the IWL stays −64 and the word
    grows by the missing bits, up to 64, so the constant keeps its ``wl`` bits of precision
    (2^−100 in ``const_wl`` 18: ``<±52,-64>``)."""
    mag = abs(value)
    if mag == 0:
        return FxType(True, wl, 1)
    iwl = iwl_for(mag)
    if iwl < -64:
        wl, iwl = min(64, wl + (-64 - iwl)), -64
    t = FxType(True, wl, min(iwl, 128))
    # rounding can carry the value past the range (e.g. 0.99999 → 1.0): then one more bit
    _, ovf = quantize_fraction(Fraction(value), t, Round.HALF_EVEN, Overflow.SATURATE)
    if ovf:
        t = FxType(True, wl, t.iwl + 1)
    return t


def _table_type(values: tuple[float, ...], wl: int) -> FxType:
    """The most precise signed type of ``wl`` bits holding every entry of a table."""
    t = _const_type(max(values, key=abs), wl)
    for v in (min(values), max(values)):
        if quantize_fraction(Fraction(v), t, Round.HALF_EVEN, Overflow.SATURATE)[1]:
            return FxType(True, wl, t.iwl + 1)
    return t
