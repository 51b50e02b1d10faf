"""Bit-exact verification of the generated targets on the golden vectors (SPEC §6–7).

The code is generated for the config (or taken from a user's folder), built with the real
tools in a temporary folder, and its self-checking testbench runs every vector set. The
vectors' metadata hash must match the design: vectors of another design prove nothing.
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .codegen import generator_for
from .config import Config
from .design import Design
from .errors import UserError
from .fixed_run import design_for
from .toolchain import require_ap_types, require_tool
from .vectors import STRESS, check_vector_files, config_hash, read_meta

C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
SAN_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", "-g",
             "-fsanitize=undefined,address", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer"]
CXX_FLAGS = ["-std=c++14", "-O2", "-Wall"]

#: the sources of each target's testbench build
SOURCES = {"c": ["fxpb_controller.c", "fxpb_tb.c"], "hls": ["fxpb_top.cpp", "fxpb_tb.cpp"]}
HASH_FILE = {"c": "fxpb_controller.h", "hls": "fxpb_top.h"}


@dataclass(frozen=True)
class SetResult:
    target: str
    vector_set: str
    passed: bool
    steps: int
    message: str

    def to_json(self) -> dict[str, Any]:
        return {"target": self.target, "set": self.vector_set, "passed": self.passed,
                "steps": self.steps, "message": self.message}


def write_target(design: Design, cfg_hash: str, target: str, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for f in generator_for(target, design, cfg_hash).files():
        (folder / f.path).write_text(f.text, encoding="utf-8")


def _check_code_hash(folder: Path, target: str, design: Design) -> None:
    f = folder / HASH_FILE[target]
    try:
        text = f.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{f}: generated {target} code not found; give the folder written by "
                        "'fxp-bilateral generate' (with c/ and hls/ inside)") from None
    m = re.search(r'FXPB_DESIGN_HASH "([0-9a-f]+)"', text)
    if not m:
        raise UserError(f"{f}: no FXPB_DESIGN_HASH; not fxp-bilateral generated code")
    if m.group(1) != design.hash:
        raise UserError(f"{f}: code is for design {m.group(1)}, the config gives "
                        f"{design.hash}; regenerate the code or pass the matching --config")


def build(target: str, src: Path, out: Path, ap_types: Path | None = None,
          sanitize: bool = False) -> Path:
    """Compile a target's testbench; returns the executable (UserError on a build failure)."""
    exe = out / (f"tb_{target}" + ("_san" if sanitize else ""))
    files = [str(src / s) for s in SOURCES[target]]
    if target == "c":
        cmd = [require_tool("gcc"), *(SAN_FLAGS if sanitize else C_FLAGS), "-o", str(exe),
               *files]
    else:
        inc = require_ap_types(ap_types)
        cmd = [require_tool("g++"), *CXX_FLAGS, "-isystem", str(inc), "-o", str(exe), *files]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        first = (r.stderr or r.stdout).strip().splitlines()
        msg = first[0] if first else "no output"
        raise UserError(f"{target}: build failed ({Path(cmd[0]).name}): {msg}")
    return exe


def run_set(exe: Path, target: str, name: str, file: Path, steps: int) -> SetResult:
    r = subprocess.run([str(exe), str(file)], capture_output=True, text=True)
    out = (r.stdout + r.stderr).strip()
    last = out.splitlines()[-1] if out else ""
    ok = r.returncode == 0 and last.startswith("PASS") and f": {steps} steps" in last
    return SetResult(target, name, ok, steps if ok else 0, last or f"exit {r.returncode}")


def verify(cfg: Config, targets: Sequence[str], vectors_dir: Path,
           code_dir: Path | None = None, ap_types: Path | None = None,
           sanitize: bool = False) -> list[SetResult]:
    meta = read_meta(vectors_dir)
    check_vector_files(vectors_dir, meta)
    design = design_for(cfg)
    if meta.get("design_hash") != design.hash:
        raise UserError(
            f"{vectors_dir}: vectors are for design {meta.get('design_hash')}, the config "
            f"gives {design.hash}; regenerate the vectors or pass the matching --config")
    for t in targets:  # tools first: fail before any work
        require_tool("gcc" if t == "c" else "g++")
        if t == "hls":
            require_ap_types(ap_types)
    results: list[SetResult] = []
    with tempfile.TemporaryDirectory(prefix="fxpb-verify-") as tmpd:
        tmp = Path(tmpd)
        for t in targets:
            if code_dir is not None:
                src = Path(code_dir) / t
                _check_code_hash(src, t, design)
            else:
                src = tmp / "src" / t
                write_target(design, config_hash(cfg), t, src)
            exe = build(t, src, tmp, ap_types)
            for name, s in meta["sets"].items():
                results.append(run_set(exe, t, name, Path(vectors_dir) / s["file"],
                                       int(s["steps"])))
            if sanitize and t == "c" and STRESS in meta["sets"]:
                san = build(t, src, tmp, sanitize=True)
                s = meta["sets"][STRESS]
                r = run_set(san, "c-sanitize", STRESS, Path(vectors_dir) / s["file"],
                            int(s["steps"]))
                results.append(r)
    return results
