"""The committed outputs (generated/ and vectors/ of the default design) and their drift check.

Like edalize's golden files: ``fxp-bilateral regenerate`` rewrites them from the current code;
``fxp-bilateral regenerate --check`` (and the test suite) lists every file that differs.
"""

from __future__ import annotations

import json
from pathlib import Path

from .config import Config
from .fileio import MARKER, write_folder
from .pipeline import Pipeline
from .targets.vectors import META, render, sets_from_runs
from .targets.writer import render_target, target_names


def expected_outputs(cfg: Config | None = None) -> dict[str, bytes]:
    """Every committed file, relative path → bytes, as the current code produces it."""
    pipe = Pipeline(cfg)
    d = pipe.design
    out: dict[str, bytes] = {}
    for t in target_names():
        for name, data in render_target(pipe.netlist, pipe.target_options, t).items():
            out[f"generated/{t}/{name}"] = data
    sets = sets_from_runs(pipe.cfg, d, pipe.fixed_runs())
    for name, data in render(pipe.cfg, d, pipe.float_model, sets).items():
        out[f"vectors/{name}"] = data
    return out


def _same(rel: str, got: bytes, want: bytes) -> bool:
    if rel == f"vectors/{META}":  # the numpy version is recorded, not compared
        try:
            a, b = json.loads(got), json.loads(want)
        except ValueError:
            return False
        a.pop("numpy_version", None)
        b.pop("numpy_version", None)
        return bool(a == b)
    return got == want


def stale_files(root: Path, expected: dict[str, bytes] | None = None) -> list[str]:
    """Paths under ``root`` that are missing, differ, or should not be there."""
    exp = expected if expected is not None else expected_outputs()
    bad = []
    for rel, want in exp.items():
        f = root / rel
        if not f.is_file() or not _same(rel, f.read_bytes(), want):
            bad.append(rel)
    for folder in {str(Path(r).parent) for r in exp}:
        d = root / folder
        if d.is_dir():
            for p in d.iterdir():
                rel = f"{folder}/{p.name}"
                if p.name != MARKER and rel not in exp:
                    bad.append(rel)
    return sorted(bad)


def regenerate(root: Path) -> None:
    """Write the committed outputs; each folder (generated/<target>, vectors) as a whole."""
    folders: dict[str, dict[str, bytes]] = {}
    for rel, data in expected_outputs().items():
        folder, name = rel.rsplit("/", 1)
        folders.setdefault(folder, {})[name] = data
    (root / "generated").mkdir(exist_ok=True)
    for folder, files in folders.items():
        write_folder(root / folder, files, force=True)
