"""DSP48E estimate of a netlist: how its products map to Virtex-5 DSP48E slices.

A DSP48E multiplies a 25-bit by an 18-bit two's complement operand. A product's operands enter
as signed words (an unsigned word needs one bit more), counted with the bits a synthesizer
actually needs: a constant without its trailing zeros (they are a free shift; a constant ±2^k
makes the product a shift, no DSP48E), and an operand computed by an exact left shift (a
rounding shift < 0) that never saturates without its always-zero low bits (with one bit left
the product is a few LUTs). A product wider than 25 × 18 is tiled as HDL synthesis does: the
A port takes 24 unsigned bits per extra tile (plus the sign in the top tile), the B port 17.

A product by a constant that ``[hardware] const_mult`` makes a shift-add (:mod:`.csd`) takes
no DSP48E. This is the netlist's own estimate; the hardware report holds it against Yosys's
count on the generated Verilog (equal on the default design and on narrow, 32-bit and 40-bit
designs, and with shift-adds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .csd import AUTO_MAX_LEVELS, CONST_MULT, ShiftAdd, shift_add_of
from .ir import products as ir_products
from .netlist import Cell, Kind, Netlist, Operand, Register, signed_bits
from .steps import Saturate, ShiftLeft

#: Virtex-5 DSP48E multiplier: 25 × 18 signed
DSP_A, DSP_B = 25, 18
#: the PXI-7841R's Virtex-5 LX30
DSP48E_BUDGET = 32


def dsp48e_count(wa: int, wb: int) -> int:
    """DSP48E slices for a signed wa × wb product (25×18 tiles; 24/17-bit steps)."""
    hi, lo = max(wa, wb), min(wa, wb)
    if hi <= DSP_A and lo <= DSP_B:
        return 1
    na = 1 + max(0, math.ceil((hi - DSP_A) / (DSP_A - 1)))
    nb = 1 + max(0, math.ceil((lo - DSP_B) / (DSP_B - 1)))
    alt_a = 1 + max(0, math.ceil((lo - DSP_A) / (DSP_A - 1)))
    alt_b = 1 + max(0, math.ceil((hi - DSP_B) / (DSP_B - 1)))
    return min(na * nb, alt_a * alt_b)


@dataclass(frozen=True)
class Product:
    """A multiplier cell: its operands' signed widths and its DSP48E slices (0: a shift, a
    product of a 1-bit operand, or a shift-add)."""

    node: str
    a: str
    b: str
    wa: int
    wb: int
    const_operand: bool
    dsp48e: int
    shift_add: ShiftAdd | None = None  #: computed by shifts and adds (``const_mult``)

    @property
    def fits_one(self) -> bool:
        """At most one DSP48E (0: a product by ±2^k, a shift)."""
        return self.dsp48e <= 1

    @property
    def impl(self) -> str:
        """``dsp48e``, ``shift-add`` (``const_mult``) or ``logic`` (a shift by ±2^k, a 1-bit
        operand: no multiplier)."""
        return "shift-add" if self.shift_add is not None else (
            "dsp48e" if self.dsp48e else "logic")


def _const_width(raws: tuple[int, ...]) -> int:
    """Signed bits of a constant multiplier without its trailing zeros (0: ±2^k, a shift);
    a per-axis constant (several raws, a ROM of the axes): a multiplier of them all."""
    if len(raws) > 1:
        return signed_bits(*raws)
    raw = raws[0]
    if raw == 0:
        return 0
    while raw % 2 == 0:
        raw //= 2
    return 0 if raw in (1, -1) else signed_bits(raw)


def _operand_width(nl: Netlist, o: Operand, consts: dict[str, tuple[int, ...]]) -> int:
    """Bits a multiplier needs for an operand (module doc)."""
    if o.kind is Kind.CONST:
        return _const_width(consts[o.src])
    src = o.src
    if o.kind is Kind.REGISTER:
        reg = nl[src]
        assert isinstance(reg, Register)
        src = reg.src
    zeros = 0
    if nl.kind(src) is Kind.CELL:
        c = nl.cell(src)
        if isinstance(c.rounding, ShiftLeft) and not isinstance(c.fit, Saturate):
            zeros = c.rounding.n  # always zero, unless saturation sets them
    return max(1, o.word.signed_width - zeros)


def _widths(nl: Netlist, c: Cell, consts: dict[str, tuple[int, ...]]) -> tuple[int, int]:
    a, b = c.operands
    return _operand_width(nl, a, consts), _operand_width(nl, b, consts)


def product_dsp48e(nl: Netlist, c: Cell) -> int:
    """DSP48E slices of one product on a multiplier (module doc)."""
    wa, wb = _widths(nl, c, {k.name: k.raws for k in nl.consts})
    return 0 if min(wa, wb) <= 1 else dsp48e_count(wa, wb)


def shift_adds(nl: Netlist, const_mult: str = "dsp") -> dict[str, ShiftAdd]:
    """The products the datapath computes as shift-adds under ``const_mult``, by node:
    ``dsp`` none, ``csd`` every product by a non-zero constant, ``auto`` those of them that
    need a DSP48E and whose adder tree is at most ``AUTO_MAX_LEVELS`` deep (:mod:`.csd`)."""
    if const_mult not in CONST_MULT:
        raise ValueError(f"const_mult {const_mult!r}: choose one of {', '.join(CONST_MULT)}")
    out: dict[str, ShiftAdd] = {}
    if const_mult == "dsp":
        return out
    for c in ir_products(nl):
        sa = shift_add_of(nl, c)
        if sa is None or (const_mult == "auto" and (
                product_dsp48e(nl, c) == 0 or sa.levels > AUTO_MAX_LEVELS)):
            continue
        out[c.name] = sa
    return out


def products(nl: Netlist, const_mult: str = "dsp") -> list[Product]:
    """Every product of the netlist with its widths and slices (shift-adds: 0 slices)."""
    out = []
    consts = {k.name: k.raws for k in nl.consts}
    sas = shift_adds(nl, const_mult)
    for c in ir_products(nl):
        a, b = c.operands
        wa, wb = _widths(nl, c, consts)
        isc = Kind.CONST in (a.kind, b.kind)
        sa = sas.get(c.name)
        n = 0 if sa is not None or min(wa, wb) <= 1 else dsp48e_count(wa, wb)
        out.append(Product(c.name, a.src, b.src, wa, wb, isc, n, sa))
    return out


def dsp48e_total(nl: Netlist, const_mult: str = "dsp") -> int:
    return sum(p.dsp48e for p in products(nl, const_mult))
