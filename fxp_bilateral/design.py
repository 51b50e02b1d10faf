"""A fixed-point design: the controller graph with a type on every node (SPEC §5).

The ``[types]`` table of a config assigns the types:

* ``[types.default]``: ``wl`` (data nodes), ``const_wl`` (constants), ``round``, ``overflow``,
  ``margin_bits`` (headroom added to ranges when IWL is derived automatically);
* ``[types.groups]`` and ``[types.nodes]``: a group or node name → a type string
  (``"<±25,3>"``, any notation of SPEC §5) or an inline table ``{type, round, overflow}``;
  ``{wl = N}`` without a type asks for a derived IWL with that word length.

Precedence: node, then group, then default. A node without an explicit type gets its IWL
from its value (constants) or from the float ranges of the scenarios plus ``margin_bits``
(SPEC §8). Constants are quantized once, round-half-even (SPEC §5). I/O nodes keep their
formats: ADC codes ⟨±adc_bits,adc_bits⟩ in, DAC codes ⟨±dac_bits,dac_bits⟩ out.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cache, cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .errors import UserError
from .fxtype import FxType, Overflow, Round, parse_type, quantize_fraction
from .graph import Graph, Node, Op

#: Virtex-5 DSP48E multiplier: 25 × 18 signed (SPEC §8)
DSP_A, DSP_B = 25, 18
#: widest exact intermediate any target computes (SPEC §5)
MAX_INTERMEDIATE_BITS = 128
#: widest intermediate the compiled int64 engine takes (one bit of headroom for rounding)
INT64_BITS = 62

DEFAULT_TYPES_FILE = Path(__file__).resolve().parent / "data" / "default_design.toml"
DEFAULT_SEED_FILE = Path(__file__).resolve().parent / "data" / "default_design_seed.toml"

_ROUND_CODE = {Round.TRUNCATE: 0, Round.HALF_UP: 1, Round.HALF_EVEN: 2}
_OVF_CODE = {Overflow.SATURATE: 0, Overflow.WRAP: 1}


@cache
def _read_cached(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def default_types_table() -> dict[str, Any]:
    """The [types] table of the committed default design (derived by range analysis)."""
    return dict(tomllib.loads(_read_cached(DEFAULT_TYPES_FILE)).get("types", {}))


def default_rules_table() -> dict[str, Any]:
    """The default design rules (word lengths and modes; IWLs derived from the ranges)."""
    return dict(tomllib.loads(_read_cached(DEFAULT_SEED_FILE)).get("types", {}))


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
    names_known = [n.name for n in graph if n.op is not Op.DELAY]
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
                hint = (f"'{name}' is a register and holds its source's type; type "
                        f"'{graph.type_owner(name)}' instead" if delay else
                        f"valid names: {', '.join(known)}")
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
    """Smallest IWL whose range holds ±magnitude (LabVIEW IWL counts the sign bit)."""
    if not math.isfinite(magnitude):
        raise ValueError("non-finite range")
    if magnitude <= 0:
        return 1 if signed else 0
    e = math.frexp(magnitude)[1]  # magnitude < 2^e
    if magnitude == 2.0 ** (e - 1):  # an exact power of two needs the bit above
        pass
    return e + (1 if signed else 0)


@dataclass(frozen=True)
class ProductInfo:
    """A multiplier: operand widths and whether it maps to one DSP48E (25×18 signed)."""

    node: str
    a: str
    b: str
    wa: int
    wb: int
    const_operand: bool
    dsp48e: int

    @property
    def fits_one(self) -> bool:
        return self.dsp48e == 1


def dsp48e_count(wa: int, wb: int) -> int:
    """DSP48E slices for a signed wa × wb product (25×18 tiles; 17-bit cascade steps)."""
    hi, lo = max(wa, wb), min(wa, wb)
    if hi <= DSP_A and lo <= DSP_B:
        return 1
    # tile the product: the A port takes 25 (24 unsigned + sign), the B port 18 (17 + sign)
    na = 1 + max(0, math.ceil((hi - DSP_A) / (DSP_A - 1)))
    nb = 1 + max(0, math.ceil((lo - DSP_B) / (DSP_B - 1)))
    alt_a = 1 + max(0, math.ceil((lo - DSP_A) / (DSP_A - 1)))
    alt_b = 1 + max(0, math.ceil((hi - DSP_B) / (DSP_B - 1)))
    return min(na * nb, alt_a * alt_b)


@dataclass(frozen=True)
class Design:
    """The graph with a :class:`NodeType` on every non-register node (SPEC §5).

    Registers (DELAY) hold their source's type. The fixed engine, the range report and every
    code generator read the types from here.
    """

    graph: Graph
    types: Mapping[str, NodeType]
    name: str = "design"

    def __post_init__(self) -> None:
        for n in self.graph:
            if n.op is not Op.DELAY and n.name not in self.types:
                raise ValueError(f"node {n.name} has no type")
        self._check_constants()
        self._check_widths()

    # --- types ---------------------------------------------------------------------------
    def type_of(self, name: str) -> NodeType:
        return self.types[self.graph.type_owner(name)]

    def fx(self, name: str) -> FxType:
        return self.type_of(name).fx

    @property
    def dialect(self) -> str:
        return "fixed"

    # --- constants -----------------------------------------------------------------------
    @cached_property
    def const_raw(self) -> dict[str, int]:
        """Raw integers of the constants: round-half-even, saturate (SPEC §5)."""
        out = {}
        for n in self.graph.consts:
            assert n.value is not None
            raw, _ = quantize_fraction(Fraction(n.value), self.fx(n.name), Round.HALF_EVEN,
                                       Overflow.SATURATE)
            out[n.name] = raw
        return out

    def const_error(self, name: str) -> tuple[float, float]:
        """(absolute, relative) quantization error of a constant."""
        n = self.graph[name]
        assert n.value is not None
        q = Fraction(self.const_raw[name]) * self.fx(name).lsb
        err = float(q - Fraction(n.value))
        return err, (err / n.value if n.value else 0.0)

    def _check_constants(self) -> None:
        for n in self.graph.consts:
            assert n.value is not None
            t = self.fx(n.name)
            _, ovf = quantize_fraction(Fraction(n.value), t, Round.HALF_EVEN, Overflow.SATURATE)
            if ovf:
                raise UserError(
                    f"constant {n.name} = {n.value:.6g} cannot be represented in {t} "
                    f"(range {float(t.min_value):.6g}..{float(t.max_value):.6g}); "
                    "widen its type in [types.nodes]")
            if self.const_raw[n.name] == 0 and n.value != 0:
                raise UserError(
                    f"constant {n.name} = {n.value:.6g} quantizes to 0 in {t}; give it more "
                    "fraction bits in [types.nodes]")

    # --- exact widths ----------------------------------------------------------------------
    def operand_fracs(self, n: Node) -> tuple[int, ...]:
        return tuple(self.fx(a).frac for a in n.args)

    def exact_frac(self, n: Node) -> int:
        """Fraction bits of a node's exact result before its own quantization."""
        f = self.operand_fracs(n)
        if n.op is Op.MUL:
            return f[0] + f[1]
        if n.op is Op.NEG:
            return f[0]
        return max(f)

    def raw_bounds(self, name: str) -> tuple[int, int]:
        """The raw values an operand can take: its constant, or its type's whole range."""
        if self.graph[name].op is Op.CONST:
            v = self.const_raw[name]
            return v, v
        t = self.fx(name)
        return t.raw_min, t.raw_max

    def _raw_bound(self, name: str) -> int:
        """Largest |raw| a node can hold (constants: their value)."""
        return max(abs(v) for v in self.raw_bounds(name))

    def alignment(self, n: Node) -> tuple[int, int]:
        """Left shifts aligning the operands of ADD/SUB/CLAMP to the exact fraction bits."""
        if n.op not in (Op.ADD, Op.SUB, Op.CLAMP):
            return 0, 0
        F = self.exact_frac(n)
        fa, fb = self.operand_fracs(n)
        return F - fa, F - fb

    def exact_extremes(self, n: Node) -> tuple[int, int, tuple[int, ...]]:
        """Extremes of a node's exact result (raw at its exact fraction bits) over all operand
        values, and the extremes of everything it holds (aligned operands included)."""
        sa, sb = self.alignment(n)
        a = self.raw_bounds(n.args[0])
        if n.op is Op.NEG:
            return -a[1], -a[0], (-a[1], -a[0])
        b = self.raw_bounds(n.args[1])
        if n.op is Op.MUL:
            prods = [x * y for x in a for y in b]
            return min(prods), max(prods), (min(prods), max(prods))
        A = (a[0] << sa, a[1] << sa)
        B = (b[0] << sb, b[1] << sb)
        if n.op is Op.ADD:
            return A[0] + B[0], A[1] + B[1], (*A, *B, A[0] + B[0], A[1] + B[1])
        if n.op is Op.SUB:
            return A[0] - B[1], A[1] - B[0], (*A, *B, A[0] - B[1], A[1] - B[0])
        held = (*A, *B, -B[0], -B[1])  # CLAMP: min(max(a, −lim), lim) is one of a, ±lim
        return min(held), max(held), held

    def exact_bits(self, n: Node) -> int:
        """Signed bits of the widest integer computed for node n (exact result, rounding
        bias and any left shift to the node's fraction bits included)."""
        F = self.exact_frac(n)
        if n.op is Op.MUL:
            m = self._raw_bound(n.args[0]) * self._raw_bound(n.args[1])
        elif n.op is Op.NEG:
            m = self._raw_bound(n.args[0])
        else:
            fa, fb = self.operand_fracs(n)
            m = (self._raw_bound(n.args[0]) << (F - fa)) + (self._raw_bound(n.args[1]) << (F - fb))
        sh = F - self.fx(n.name).frac
        if sh < 0:
            m <<= -sh
        else:
            m += 1 << max(sh - 1, 0)
        return m.bit_length() + 1

    @cached_property
    def max_exact_bits(self) -> int:
        return max(self.exact_bits(n) for n in self.graph.quantized)

    def _check_widths(self) -> None:
        for n in self.graph.quantized:
            bits = self.exact_bits(n)
            if bits > MAX_INTERMEDIATE_BITS:
                raise UserError(
                    f"node {n.name} needs a {bits}-bit exact intermediate (> "
                    f"{MAX_INTERMEDIATE_BITS}); narrow its operands' types or align their "
                    "fraction bits in [types]")

    @cached_property
    def exact_int64(self) -> bool:
        """True when every exact intermediate fits the compiled int64 engine."""
        return self.max_exact_bits <= INT64_BITS and all(
            self.fx(n.name).fits_int64 for n in self.graph if n.op is not Op.DELAY)

    # --- engine tables -------------------------------------------------------------------------
    def const_row(self) -> np.ndarray:
        return self._const_row

    @cached_property
    def _const_row(self) -> np.ndarray:
        vals = [self.const_raw[n.name] for n in self.graph.consts]
        return np.array(vals, dtype=np.int64 if self.exact_int64 else object)

    def type_table(self) -> np.ndarray:
        """(n_quantized, 7) per-node parameters sa, sb, sh, lo, hi, rm, om (program.py)."""
        return self._type_table

    @cached_property
    def _type_table(self) -> np.ndarray:
        rows = []
        for n in self.graph.quantized:
            F = self.exact_frac(n)
            sa, sb = self.alignment(n)
            t = self.type_of(n.name)
            rows.append([sa, sb, F - t.fx.frac, t.fx.raw_min, t.fx.raw_max,
                         _ROUND_CODE[t.rnd], _OVF_CODE[t.ovf]])
        return np.array(rows, dtype=np.int64 if self.exact_int64 else object)

    # --- hardware figures ------------------------------------------------------------------------
    def products(self) -> list[ProductInfo]:
        out = []
        for n in self.graph.of(Op.MUL):
            a, b = n.args
            ta, tb = self.fx(a), self.fx(b)
            wa = ta.wl + (0 if ta.signed else 1)
            wb = tb.wl + (0 if tb.signed else 1)
            isc = self.graph[a].op is Op.CONST or self.graph[b].op is Op.CONST
            out.append(ProductInfo(n.name, a, b, wa, wb, isc, dsp48e_count(wa, wb)))
        return out

    @property
    def dsp48e_total(self) -> int:
        return sum(p.dsp48e for p in self.products())

    # --- identity ---------------------------------------------------------------------------------
    def canonical(self) -> list[dict[str, Any]]:
        """Everything generated code depends on, node by node (for the design hash)."""
        rows = []
        for n in self.graph:
            row: dict[str, Any] = {"name": n.name, "op": n.op.value, "args": list(n.args)}
            if n.op is Op.DELAY:
                row["prime"] = n.prime
            else:
                t = self.type_of(n.name)
                row["type"] = str(t.fx)
                if n.quantizes:
                    row["round"], row["overflow"] = t.rnd.value, t.ovf.value
            if n.op is Op.CONST:
                row["raw"] = self.const_raw[n.name]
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
        if n.op is Op.DELAY:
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
        if n.op is Op.CONST:
            assert n.value is not None
            if fx is None:
                w = wl or tc.const_wl
                fx = _const_type(n.value, w)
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
    """The most precise signed type of ``wl`` bits holding ``value`` (IWL from the value)."""
    mag = abs(value)
    if mag == 0:
        return FxType(True, wl, 1)
    iwl = iwl_for(mag)
    t = FxType(True, wl, max(min(iwl, 128), -64))
    # rounding can carry the value past the range (e.g. 0.99999 → 1.0): then one more bit
    _, ovf = quantize_fraction(Fraction(value), t, Round.HALF_EVEN, Overflow.SATURATE)
    if ovf:
        t = FxType(True, wl, t.iwl + 1)
    return t
