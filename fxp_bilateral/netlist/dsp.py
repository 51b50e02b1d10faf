"""DSP48E estimate of a netlist: how its products map to Virtex-5 DSP48E slices.

A DSP48E multiplies a 25-bit by an 18-bit two's complement operand. A product's operands
enter as signed words (an unsigned word needs one bit more); a product wider than 25 × 18 is
tiled as an HDL synthesis tool does: the A port takes 24 unsigned bits per extra tile (plus
the sign in the top tile), the B port 17. This is the netlist's own estimate; the hardware
report holds it against Yosys's count on the generated Verilog.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..model.graph import Op
from .netlist import Kind, Netlist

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
    """A multiplier cell: its operands' signed widths and its DSP48E slices."""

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


def products(nl: Netlist) -> list[Product]:
    out = []
    for c in nl.cells:
        if c.op is not Op.MUL:
            continue
        a, b = c.operands
        wa, wb = a.word.signed_width, b.word.signed_width
        isc = Kind.CONST in (a.kind, b.kind)
        out.append(Product(c.name, a.src, b.src, wa, wb, isc, dsp48e_count(wa, wb)))
    return out


def dsp48e_total(nl: Netlist) -> int:
    return sum(p.dsp48e for p in products(nl))
