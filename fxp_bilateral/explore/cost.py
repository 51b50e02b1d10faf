"""Costs of a fixed-point design, read off its netlist (for the per-node optimisation).

* ``bits``: the word lengths of the optimised nodes, summed (register and wiring width);
* ``dsp48e``: the netlist's DSP48E estimate (equal to Yosys's count on the designs checked,
  see netlist/dsp.py), ties broken by bits;
* ``lut``: a netlist LUT estimate of the fully parallel datapath: per cell its operation (an
  adder, subtractor or comparison as wide as its exact word; products go to DSP48E), its
  rounding bias adder, and its saturation (a comparison as wide as the rounded word and a
  select as wide as the node), one LUT per bit each — a model, held against Yosys in the
  README; ties broken by bits.

With ``[hardware] const_mult`` ``csd`` or ``auto`` the products made shift-adds cost no
DSP48E and one LUT per bit of each of their adders (netlist/csd.py).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import UserError
from ..netlist.dsp import dsp48e_total, shift_adds
from ..netlist.ir import products
from ..netlist.netlist import Netlist
from ..netlist.steps import Saturate

COSTS = ("bits", "dsp48e", "lut")


def bits(nl: Netlist, nodes: Sequence[str]) -> int:
    return sum(nl.cell(n).out.width for n in nodes)


def lut_estimate(nl: Netlist, const_mult: str = "dsp") -> int:
    """One LUT per bit of each adder, comparison and select (module doc)."""
    total = 0
    sas = shift_adds(nl, const_mult)
    multiplies = {c.name for c in products(nl)}
    for c in nl.cells:
        if c.name not in multiplies:
            total += c.exact.width
        elif c.name in sas:
            total += sas[c.name].adders * c.exact.width
        if c.bias is not None:
            total += c.bias.width
        if isinstance(c.fit, Saturate):
            total += c.rounding.width + c.out.width
    return total


def cost_of(nl: Netlist, kind: str, nodes: Sequence[str], const_mult: str = "dsp"
            ) -> tuple[int, int]:
    """(cost, bits): the cost to minimise and the tie-break."""
    b = bits(nl, nodes)
    if kind == "bits":
        return b, b
    if kind == "dsp48e":
        return dsp48e_total(nl, const_mult), b
    if kind == "lut":
        return lut_estimate(nl, const_mult), b
    raise UserError(f"--cost {kind}: choose one of {', '.join(COSTS)}")
