"""The targets, by class, in the order ``all`` runs them."""

from __future__ import annotations

from ..errors import UserError
from .base import Target
from .c import CTarget
from .hls import HlsTarget
from .verilog import VerilogTarget
from .vhdl import VhdlTarget

TARGETS: tuple[type[Target], ...] = (CTarget, HlsTarget, VerilogTarget, VhdlTarget)


def targets() -> dict[str, type[Target]]:
    """Every target, by name."""
    return {cls.name: cls for cls in TARGETS}


def target(name: str) -> type[Target]:
    """The target called ``name`` (UserError naming the valid ones)."""
    ts = targets()
    if name not in ts:
        raise UserError(f"unknown target '{name}'; choose {', '.join(ts)} or all")
    return ts[name]
