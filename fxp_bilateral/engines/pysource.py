"""Generated Python source as statements: a line, or a block (a head such as ``if x:`` and
the statements under it). The kernels' spellings return statements; :func:`lines` owns the
indentation (four spaces a level), so no spelling writes a leading space."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Block:
    """``head`` (ending in a colon) and the statements it governs."""

    head: str
    body: tuple[str | Block, ...]


#: a statement: one line (code or a comment) or a block
Stmt = str | Block


def block(head: str, *body: Stmt | Iterable[Stmt]) -> Block:
    """A block of ``body``: statements, or lists of them (flattened in order)."""
    out: list[Stmt] = []
    for b in body:
        if isinstance(b, (str, Block)):
            out.append(b)
        else:
            out.extend(b)
    return Block(head, tuple(out))


def lines(stmts: Iterable[Stmt], depth: int = 0) -> list[str]:
    """The statements as source lines, each block's body one level deeper (an empty line
    stays empty)."""
    pad = "    " * depth
    out: list[str] = []
    for s in stmts:
        if isinstance(s, Block):
            out.append(pad + s.head)
            out += lines(s.body, depth + 1)
        else:
            out.append(pad + s if s else "")
    return out
