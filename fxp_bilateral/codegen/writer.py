"""Writing generated targets into folders (each replaced as a whole, atomically)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..design import Design
from ..errors import UserError
from ..fileio import check_out_dir, write_folder
from .base import generator_for

#: targets available from the command line ("all" expands to every one of them)
TARGETS_AVAILABLE = ("c", "hls")
TARGET_CHOICES = (*TARGETS_AVAILABLE, "all")


def expand_targets(target: str) -> list[str]:
    if target == "all":
        return list(TARGETS_AVAILABLE)
    if target not in TARGETS_AVAILABLE:
        raise UserError(f"unknown target '{target}'; choose {', '.join(TARGET_CHOICES)}")
    return [target]


def render_target(d: Design, cfg_hash: str, target: str) -> dict[str, bytes]:
    return {f.path: f.text.encode() for f in generator_for(target, d, cfg_hash).files()}


def write_targets(d: Design, cfg_hash: str, targets: Sequence[str], out: Path,
                  force: bool = False) -> None:
    rendered = {t: render_target(d, cfg_hash, t) for t in targets}  # all before any write
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a folder; choose another --out")
    if not out.exists() and not out.resolve().parent.is_dir():
        raise UserError(f"{out}: parent folder does not exist; create it first")
    for t in targets:
        if out.exists():
            check_out_dir(out / t, force)
    out.mkdir(parents=True, exist_ok=True)
    for t, files in rendered.items():
        write_folder(out / t, files, force=force)
