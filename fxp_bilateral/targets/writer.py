"""Writing generated targets into folders (each replaced as a whole, atomically)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..errors import UserError
from ..fileio import check_out_dir, make_marked_dir, make_parent, write_folder
from ..netlist.netlist import Netlist
from .base import TargetOptions
from .registry import target, targets


def target_names() -> list[str]:
    return list(targets())


def expand_targets(name: str) -> list[str]:
    """``all`` → every target; else the one named (UserError naming the valid ones)."""
    if name == "all":
        return target_names()
    return [target(name).name]


def render_target(nl: Netlist, opts: TargetOptions, name: str) -> dict[str, bytes]:
    """The files of one target, relative path → bytes."""
    return {f.path: f.text.encode() for f in target(name)(nl, opts).files()}


def write_targets(nl: Netlist, opts: TargetOptions, names: Sequence[str], out: Path,
                  force: bool = False) -> None:
    write_rendered({t: render_target(nl, opts, t) for t in names}, out, force)


def write_rendered(rendered: dict[str, dict[str, bytes]], out: Path, force: bool = False
                   ) -> None:
    """Rendered targets (name → path → bytes) into ``out/<target>/``, each replaced as a
    whole (``out`` made, and marked, if missing)."""
    names = list(rendered)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a folder; choose another --out")
    make_parent(out)
    if not out.exists() and not out.resolve().parent.is_dir():
        raise UserError(f"{out}: parent folder does not exist; create it first")
    for t in names:
        if out.exists():
            check_out_dir(out / t, force)
    if not out.exists():
        make_marked_dir(out)
    for t, files in rendered.items():
        write_folder(out / t, files, force=force)
