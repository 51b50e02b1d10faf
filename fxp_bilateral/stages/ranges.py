"""Range analysis and the proposed design.

1. Run the float closed loop of every scenario, record min/max of every node.
2. Propose IWL = bits for max |range| + margin, per node; keep the WL (and modes) the config
   gives. Constants get their IWL from their value; I/O codes keep their formats.
3. Float ranges alone under-size cancellation nodes (u_c: its operands' quantization noise
   exceeds its float range), so the proposal is checked by a fixed-point closed loop of every
   scenario: a node whose fixed range needs more bits, or that overflowed, gets them, and the
   check repeats until a run has zero overflows.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import Config, config_to_toml
from ..engines.differences import node_ranges, total_overflows
from ..engines.sim import axis_runs, simulate
from ..errors import UserError
from ..fixedpoint.design import Design, iwl_for, parse_types_table, resolve_design
from ..fixedpoint.fxtype import FxType
from ..fixedpoint.types_table import explicit_types

if TYPE_CHECKING:
    from ..pipeline import Pipeline


@dataclass
class Proposal:
    design: Design
    float_ranges: dict[str, tuple[float, float]]
    fixed_ranges: dict[str, tuple[float, float]]
    iterations: int
    widened: dict[str, int] = field(default_factory=dict)  #: node → bits added by the check
    overflows: int = 0

    def types_table(self, base: dict[str, Any]) -> dict[str, Any]:
        return explicit_types(self.design, base)


def propose(pipe: Pipeline, margin_bits: int | None = None, max_iter: int = 8) -> Proposal:
    """IWL per node from the float ranges + margin, checked by fixed-point closed loops."""
    cfg = pipe.cfg
    graph = pipe.graph
    tc = parse_types_table(cfg.types, graph, cfg.source)
    margin = tc.margin_bits if margin_bits is None else margin_bits
    fr = pipe.float_ranges
    # WL and modes per node as the config gives them (explicit types keep their WL)
    base = resolve_design(graph, cfg.types, cfg.source, float_ranges=lambda: fr)
    iwl: dict[str, int] = {}
    for n in graph.quantized:
        if n.io is not None:
            continue
        lo, hi = fr[n.name]
        iwl[n.name] = iwl_for(max(abs(lo), abs(hi))) + margin
    widened: dict[str, int] = {}
    scs = list(cfg.params.scenarios)
    for it in range(1, max_iter + 1):
        types = dict(base.types)
        for name, i in iwl.items():
            t = base.types[name]
            try:
                fx = FxType(t.fx.signed, t.fx.wl, max(-64, min(128, i)))
            except ValueError as e:
                raise UserError(f"ranges: node {name}: {e}") from None
            types[name] = replace(t, fx=fx)
        design = Design(graph, types, name="proposed")
        res = simulate([r for s in scs for r in axis_runs(cfg.params, s, design)],
                       record=False, track_ranges=True)  # every axis: one datapath
        xr = node_ranges(graph, res, design)
        ovf = total_overflows(res)
        changed = False
        for name in iwl:
            lo, hi = xr[name]
            need = iwl_for(max(abs(lo), abs(hi))) + margin
            overflowed = any(
                r.overflow_counts[graph.quantized.index(graph[name])] for r in res)
            if overflowed:
                need = max(need, iwl[name] + 1)
            if need > iwl[name]:
                widened[name] = widened.get(name, 0) + need - iwl[name]
                iwl[name] = need
                changed = True
        if not changed and ovf == 0:
            return Proposal(design, fr, xr, it, widened, 0)
    return Proposal(design, fr, xr, max_iter, widened, ovf)


def proposal_toml(cfg: Config, p: Proposal, margin_bits: int, folder: Path | None = None
                  ) -> str:
    """The proposal as a config (``folder``: where it is written, :func:`config_to_toml`)."""
    header = (
        "Proposed fixed-point design (fxp-bilateral ranges).\n"
        f"IWL per node: float ranges of all scenarios + {margin_bits} margin bit(s), widened\n"
        "where a fixed-point closed loop needed more (cancellation nodes);\n"
        f"checked: {p.overflows} overflows in the fixed-point closed loop of every scenario.")
    table = p.types_table(dict(cfg.types))
    text = config_to_toml(replace(cfg, types=table), header=header, folder=folder)
    return text + "\n" + ranges_comment(p)


def ranges_comment(p: Proposal) -> str:
    lines = ["# ranges per node: float closed loop | fixed closed loop (proposed design)"]
    for n in p.design.graph:
        if not n.quantizes:
            continue
        flo, fhi = p.float_ranges[n.name]
        xlo, xhi = p.fixed_ranges[n.name]
        w = f"  (+{p.widened[n.name]} bit by the fixed check)" if n.name in p.widened else ""
        lines.append(f"#   {n.name:10s} {str(p.design.fx(n.name)):12s} float [{flo:+.4g}, "
                     f"{fhi:+.4g}]  fixed [{xlo:+.4g}, {xhi:+.4g}]{w}")
    return "\n".join(lines) + "\n"
