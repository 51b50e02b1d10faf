"""Every target's reserved and taken names, checked when a controller's graph loads, so that
a node no target can spell is refused by every command at once (not at code generation).

The names are the targets' own (:data:`~fxp_bilateral.targets.base.C_RESERVED`,
:data:`~fxp_bilateral.targets.c.C_TAKEN`, :data:`~fxp_bilateral.targets.hls.HLS_TAKEN`,
:data:`~fxp_bilateral.targets.hdl.RESERVED`, :data:`~fxp_bilateral.targets.hdl.CONTROL_PORTS`);
each target keeps its own check too (a netlist built another way meets it there)."""

from __future__ import annotations

from ..errors import UserError
from ..model.graph import SOURCES, Graph


def check_names(g: Graph) -> None:
    """A UserError naming the first node that a target cannot spell: the C and HLS I/O (and
    C register) names that are C/C++ keywords, identifiers the generated code declares or
    start with the generator's prefix; the HDL port names that are reserved words or control
    ports."""
    from .base import C_RESERVED
    from .c import C_TAKEN
    from .hdl_parts import CONTROL_PORTS, RESERVED
    from .hls import HLS_TAKEN

    io = [*(n.name for n in g.inputs), *g.outputs]
    cells = {f"n_{n.name}" for n in g if n.op not in SOURCES}
    for target, names, taken in (("C", io + [d.name for d in g.delays], C_TAKEN),
                                 ("HLS", io, HLS_TAKEN)):
        for n in names:
            if n in C_RESERVED or n in taken or n in cells or n.lower().startswith("fxpb"):
                raise UserError(f"{target} target: node '{n}' would be an identifier named "
                                "after a C/C++ keyword or a name the generated code uses; "
                                "rename the node")
    for n in io:
        if n.lower() in RESERVED or n.lower() in CONTROL_PORTS:
            raise UserError(f"HDL targets: I/O node '{n}' would be a port named after a "
                            "reserved word or a control port; rename the node")
