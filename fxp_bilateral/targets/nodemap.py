"""From a synthesized or routed netlist back to the controller's nodes.

The generated Verilog names every signal after its node (:mod:`.hdl`: ``e_<node>`` exact
result, ``p_<node>`` product register, ``q_<node>`` fitted result, ``n_<node>`` its register,
``s_<register>``, ``K_<const>``, ``r_<input>`` …), and Yosys keeps the source position of what
it maps (``fxpb_top.v:739.34-739.74``) on nets and cells. :class:`NodeMap` reads one generated
``fxpb_top.v`` and answers, for a source position or a signal name, the node it computes: a
path through the mapped netlist (cells, nets) becomes a list of node names. On the
resource-shared datapath a path may also pass a multiplier unit (``u<k>``) or a register shared
by lifetime (``R<k>``); those are named as such.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from ..netlist.netlist import Netlist

#: prefixes of per-node signals (hdl module doc), longest first
_PREFIXES = ("oa", "ob", "ma", "mb", "bs", "hi", "lo", "ov", "e", "p", "r", "q", "n", "s", "o",
             "K")
_IDENT = re.compile(r"\\?([A-Za-z_][A-Za-z0-9_$]*)")
#: a source position of the generated top: ``[path/]fxpb_top.v:LINE.COL-LINE.COL``
_POS = re.compile(r"(?:^|[/|])fxpb_top\.v:(\d+)\.\d+-(\d+)\.\d+")
#: a sized Verilog literal (its digits are no identifiers)
_LITERAL = re.compile(r"\d+'s?[bBoOdDhH][0-9a-fA-F_xXzZ]+")


class NodeMap:
    """Line numbers and signal names of one generated ``fxpb_top.v`` → node names."""

    def __init__(self, nl: Netlist, verilog: str) -> None:
        self.names = {*(i.name for i in nl.inputs), *(k.name for k in nl.consts),
                      *(r.name for r in nl.registers), *(c.name for c in nl.cells)}
        self.line_node: dict[int, str] = {}
        #: a multiplier's operand wire (ma_/mb_<product>) is the value it reads: its node
        self.alias: dict[str, str] = {}
        for k, line in enumerate(verilog.splitlines(), start=1):
            code = _LITERAL.sub(" ", line.split("//", 1)[0])
            idents = [m.group(1) for m in _IDENT.finditer(code)]
            nodes: list[tuple[str, str]] = []
            for i in idents:
                n = self.node_of_signal(i)
                if n is not None:
                    nodes.append((i, n))
            if not nodes:
                continue
            first, node = nodes[0]
            if re.match(r"(?:ma|mb)_", first) and "=" in code and len(nodes) > 1:
                node = nodes[1][1]
                self.alias[first] = node
            self.line_node[k] = node

    def node_of_signal(self, ident: str) -> str | None:
        """The node a generated signal name stands for (``e_u_c`` → ``u_c``; ``up_u0`` →
        ``u0``; ``R3`` → ``R3``), or None (control signals, Yosys's own names)."""
        base = ident.split("[", 1)[0].lstrip("\\")
        if base in self.alias:
            return self.alias[base]
        if base in self.names:
            return base
        m = re.fullmatch(r"(?:up|um|ua|ub)_(u\d+)", base)
        if m:
            return m.group(1)
        if re.fullmatch(r"R\d+", base):
            return base
        m = re.fullmatch(r"v_(\w+)_\d+", base)  # a primed register's value in stage k
        if m and m.group(1) in self.names:
            return m.group(1)
        for pre in _PREFIXES:
            if base.startswith(pre + "_") and base[len(pre) + 1:] in self.names:
                return base[len(pre) + 1:]
        return None

    def nodes_at(self, src: str | Iterable[str]) -> list[str]:
        """Nodes of the generated top's lines a Yosys ``src`` attribute (or a list of them)
        names, in order."""
        texts = [src] if isinstance(src, str) else list(src)
        out: list[str] = []
        for t in texts:
            for m in _POS.finditer(t):
                lo, hi = int(m.group(1)), int(m.group(2))
                if hi - lo > 3:  # a whole process (the clocked block): names nothing
                    continue
                for ln in range(lo, hi + 1):
                    n = self.line_node.get(ln)
                    if n is not None and n not in out:
                        out.append(n)
        return out


def ordered_unique(seq: Iterable[str]) -> list[str]:
    """Each name once, at its first place."""
    out: list[str] = []
    for s in seq:
        if s not in out:
            out.append(s)
    return out
