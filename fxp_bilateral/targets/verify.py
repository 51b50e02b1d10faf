"""Bit-exact verification of the generated targets on the golden vectors.

The code is generated for the config (or taken from a user's folder), built with the real tools
in a temporary folder by each of the target's testbenches, and run on every vector set. The
vectors' metadata hash must match the design: vectors of another design prove nothing. Every
tool every requested testbench needs is looked up before any work starts.

``netlist`` (``verify verilog --netlist xc7|ecp5``): instead of the RTL testbenches, the
synthesized netlist of the Verilog under Verilator with Yosys's models of the primitives
(:mod:`.gatelevel`), every step of every set.
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Protocol

from ..config import Config
from ..errors import ToolFailure, UserError
from ..fixedpoint.design import Design
from ..netlist.netlist import Netlist
from ..toolchain import require_ap_types, require_tool
from .base import SetResult, Target, TargetOptions, Testbench
from .registry import target
from .vectors import OPEN_LOOP, check_vector_files, read_meta


class Pipeline(Protocol):
    """What a target's run reads of a pipeline (:class:`fxp_bilateral.pipeline.Pipeline`):
    the targets sit below it and do not import it."""

    cfg: Config

    @property
    def design(self) -> Design: ...

    @property
    def netlist(self) -> Netlist: ...

    @property
    def target_options(self) -> TargetOptions: ...

__all__ = ["SetResult", "verify", "write_target", "run_set", "required_tools"]


def write_target(pipe: Pipeline, name: str, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for f in target(name)(pipe.netlist, pipe.target_options).files():
        (folder / f.path).write_text(f.text, encoding="utf-8")


def _check_code_hash(folder: Path, cls: type[Target], design_hash: str, axes: int = 1
                     ) -> None:
    f = folder / cls.hash_file
    try:
        text = f.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{f}: generated {cls.name} code not found; give the folder written by "
                        f"'fxp-bilateral generate' (with {cls.name}/ inside)") from None
    pat = re.escape(cls.hash_pattern).replace(re.escape("{hash}"), "([0-9a-f]+)")
    m = re.search(pat, text)
    if not m:
        raise UserError(f"{f}: no design hash; not fxp-bilateral generated code")
    if m.group(1) != design_hash:
        raise UserError(f"{f}: code is for design {m.group(1)}, the config gives "
                        f"{design_hash}; regenerate the code or pass the matching --config")
    n = re.search(r"FXPB_N_AXES (\d+)", text)
    if (int(n.group(1)) if n else 1) != axes:
        raise UserError(f"{f}: code is for {int(n.group(1)) if n else 1} axis pair(s), the "
                        f"config gives [axes] n = {axes}; regenerate the code or pass the "
                        "matching --config")


def testbenches_of(name: str, sanitize: bool = False, netlist: Testbench | None = None
                   ) -> list[Testbench]:
    """The testbenches that verify target ``name``: its own, or the gate-level one."""
    if netlist is not None:
        if name != "verilog":
            raise UserError(f"--netlist simulates the synthesized Verilog; give the verilog "
                            f"target, not {name}")
        return [netlist]
    return target(name).testbenches(sanitize)


def required_tools(names: Sequence[str], sanitize: bool = False,
                   ap_types: Path | None = None, netlist: Testbench | None = None
                   ) -> dict[str, str]:
    """Every tool the testbenches of ``names`` need, found on PATH (UserError naming the first
    one missing and how to install it)."""
    tools: dict[str, str] = {}
    for n in names:
        for tb in testbenches_of(n, sanitize, netlist):
            for t in tb.tools:
                tools[t] = require_tool(t)
            if tb.needs_ap_types:
                tools["ap_types"] = str(require_ap_types(ap_types).path)
    return tools


def run_set(cmd: list[str], tb: Testbench, target_name: str, set_name: str, file: Path,
            total: int, limit: int | None) -> SetResult:
    """One vector file through a built testbench; PASS only with the expected step count."""
    want = total if limit is None else min(limit, total)
    try:
        r = subprocess.run([*cmd, *tb.run_args(file, limit)], capture_output=True, text=True,
                           timeout=tb.timeout_s)
    except subprocess.TimeoutExpired:
        return SetResult(target_name, tb.name, set_name, False, 0, total,
                         f"timed out after {tb.timeout_s:.0f} s")
    out = (r.stdout + r.stderr).strip()
    lines = [ln for ln in out.splitlines() if ln.startswith(("PASS", "FAIL"))]
    last = lines[-1] if lines else (out.splitlines()[-1] if out else "")
    ok = r.returncode == 0 and last.startswith("PASS") and last.endswith(f": {want} steps")
    return SetResult(target_name, tb.name, set_name, ok, want if ok else 0, total,
                     last or f"exit {r.returncode}")


def verify(pipe: Pipeline, names: Sequence[str], vectors_dir: Path,
           code_dir: Path | None = None, ap_types: Path | None = None,
           sanitize: bool = False, full: bool = False,
           log: Callable[[str], None] = lambda s: None,
           netlist: Testbench | None = None) -> list[SetResult]:
    """Build every testbench of the targets ``names`` and run it on every vector set.

    ``full``: every step of every set in every simulator (else slow simulators run the stress
    set and the first ``max_steps`` steps of the others, or on a resource-shared datapath the
    first ``max_steps_shared`` steps of every set, as each testbench states). ``netlist``: the
    gate-level testbench (:func:`.gatelevel.netlist_testbench`) instead of the RTL ones."""
    vectors_dir = Path(vectors_dir)
    meta = read_meta(vectors_dir)
    check_vector_files(vectors_dir, meta)
    design = pipe.design
    if meta.get("design_hash") != design.hash:
        raise UserError(
            f"{vectors_dir}: vectors are for design {meta.get('design_hash')}, the config "
            f"gives {design.hash}; regenerate the vectors or pass the matching --config")
    axes = pipe.cfg.params.axes.n
    if meta.get("axes", 1) != axes:
        raise UserError(
            f"{vectors_dir}: vectors are for {meta.get('axes', 1)} axis pair(s), the config "
            f"gives [axes] n = {axes}; regenerate the vectors or pass the matching --config")
    tools = required_tools(names, sanitize, ap_types, netlist)  # every tool before any work
    classes = [target(n) for n in names]
    if code_dir is not None:
        for cls in classes:
            _check_code_hash(Path(code_dir) / cls.name, cls, design.hash, axes)
    jobs = max(1, min(os.cpu_count() or 1, 4))
    with tempfile.TemporaryDirectory(prefix="fxpb-verify-") as tmpd:
        tmp = Path(tmpd)
        builds = []
        for cls in classes:
            if code_dir is not None:
                src = Path(code_dir) / cls.name
            else:
                src = tmp / "src" / cls.name
                write_target(pipe, cls.name, src)
            for tb in testbenches_of(cls.name, sanitize, netlist):
                work = tmp / "build" / f"{cls.name}-{tb.name}"
                work.mkdir(parents=True)
                builds.append((cls.name, tb, src, work))

        def build(b: tuple[str, Testbench, Path, Path]) -> list[str] | str:
            """The testbench's command, or the one line of its build's failure."""
            name, tb, src, work = b
            log(f"  building {name} with {tb.name} ...")
            try:
                return tb.build(src, work, tools)
            except ToolFailure as e:
                return str(e)

        with ThreadPoolExecutor(max_workers=jobs) as ex:  # the tools run in subprocesses
            cmds = list(ex.map(build, builds))
            runs: list[tuple | SetResult] = []  # type: ignore[type-arg]
            for (name, tb, _, _), cmd in zip(builds, cmds, strict=True):
                for set_name, s in meta["sets"].items():
                    open_loop = s.get("kind") in OPEN_LOOP  # stress, directed: short
                    if tb.stress_only and not open_loop:
                        continue
                    if isinstance(cmd, str):  # every set of a testbench that did not build
                        runs.append(SetResult(name, tb.name, set_name, False, 0,
                                              int(s["steps"]), cmd))
                        continue
                    limit = None if full else tb.steps_for(
                        set_name, s.get("kind") == "stress", pipe.target_options.dsp > 0,
                        str(s.get("kind", "")))
                    runs.append((cmd, tb, name, set_name, vectors_dir / s["file"],
                                 int(s["steps"]), limit))
            log(f"  running {sum(not isinstance(r, SetResult) for r in runs)} vector sets ...")
            return list(ex.map(lambda r: r if isinstance(r, SetResult) else run_set(*r), runs))
