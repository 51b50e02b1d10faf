"""Plain-text tables whose columns fit their widest cell (every report of the command line)."""

from __future__ import annotations

from collections.abc import Sequence


def table(rows: Sequence[Sequence[str]], align: str, gap: int = 2) -> list[str]:
    """``rows`` (the first the header, more header rows allowed) as aligned lines: each column
    as wide as its widest cell, ``align`` one letter per column (``l`` left, ``r`` right),
    columns ``gap`` spaces apart. Lines end with their last cell (a left-aligned last column
    is not padded)."""
    n = len(align)
    for r in rows:
        if len(r) != n:
            raise ValueError(f"row of {len(r)} cells in a table of {n} columns: {r}")
    widths = [max(len(r[i]) for r in rows) for i in range(n)]
    sep = " " * gap
    out = []
    for r in rows:
        cells = [c.ljust(w) if a == "l" else c.rjust(w) for c, w, a in
                 zip(r, widths, align, strict=True)]
        line = sep.join(cells)
        out.append(line.rstrip() if align[-1] == "l" else line)
    return out
