"""Golden vectors, generated code and their verification with the real tools, as data."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import UserError
from ..fileio import make_parent
from ..pipeline import Pipeline
from ..targets.base import SetResult
from ..targets.coverage import Coverage
from ..targets.registry import target as target_class
from ..targets.vectors import META, render, sets_from_runs, write_vectors
from ..targets.writer import expand_targets, render_target, write_rendered
from ..textable import table
from ..toolchain import ApTypes, require_ap_types

Log = Callable[[str], None]

#: where ``vectors`` writes and ``verify`` reads by default (relative to the working folder)
DEFAULT_VECTORS = Path("build/vectors")
#: where ``generate`` writes by default
DEFAULT_GENERATED = Path("build/generated")


@dataclass(frozen=True)
class Vectors:
    """The golden vector files of a design: ``files`` name → bytes (``meta.json`` and one
    ``NAME.txt`` per set), and where they were written (None: not written)."""

    design_hash: str
    files: dict[str, bytes]
    folder: Path | None = None

    @property
    def meta(self) -> dict[str, Any]:
        """``meta.json`` (docs/reference.md, Golden vectors)."""
        data: dict[str, Any] = json.loads(self.files[META])
        return data

    @property
    def sets(self) -> list[str]:
        return list(self.meta["sets"])

    @property
    def total_bytes(self) -> int:
        return sum(len(b) for b in self.files.values())

    @property
    def coverage(self) -> Coverage:
        """What the sets exercise (``meta.json`` ``coverage``)."""
        return Coverage.from_json(self.meta.get("coverage", {}))

    def to_json(self) -> dict[str, Any]:
        return self.meta

    def write(self, out: Path, force: bool = False) -> Vectors:
        """Write the folder ``out`` (replaced as a whole; its missing parent is made)."""
        out = Path(out)
        make_parent(out)
        write_vectors(out, self.files, force=force)
        return Vectors(self.design_hash, self.files, out)


def vectors(pipe: Pipeline, scenario: str = "all", out: Path | None = None,
            force: bool = False) -> Vectors:
    """Each scenario's fixed-point closed loop (``all`` or one name) and the stress set as
    golden vectors; written to ``out`` when given."""
    scs = pipe.select(scenario)
    d = pipe.design
    files = render(pipe.cfg, d, pipe.float_model, sets_from_runs(pipe.cfg, d,
                                                                  pipe.fixed_runs(scs)))
    v = Vectors(d.hash, files)
    return v if out is None else v.write(out, force)


@dataclass(frozen=True)
class Generated:
    """Generated code: per target its files (relative path → bytes)."""

    design_hash: str
    files: dict[str, dict[str, bytes]]
    folder: Path | None = None  #: each target in folder/<target>/ (None: not written)
    note: str | None = None  #: e.g. fewer multiplier units used than asked for

    @property
    def targets(self) -> list[str]:
        return list(self.files)

    def to_json(self) -> dict[str, Any]:
        return {"design_hash": self.design_hash,
                "targets": {t: sorted(f) for t, f in self.files.items()}}

    def write(self, out: Path, force: bool = False) -> Generated:
        """Each target into ``out/<target>/`` (replaced as a whole)."""
        out = Path(out)
        write_rendered(self.files, out, force)
        return Generated(self.design_hash, self.files, out, self.note)


def units_note(pipe: Pipeline) -> str | None:
    """When ``[hardware] dsp`` (``--dsp N``) asks for more multiplier units than the shared
    schedule can use, say how many it uses."""
    hw = pipe.cfg.params.hardware
    if hw.dsp <= 0:
        return None
    from ..netlist.share import shared_schedule

    sched = shared_schedule(pipe.netlist, hw.dsp, hw.max_levels,
                            pipe.target_options.period_cycles)
    used = len(sched.units or ())
    if used >= hw.dsp:
        return None
    return (f"--dsp {hw.dsp}: the schedule uses {used} multiplier units (no stage issues "
            f"more than {used} products); the datapath has {used}, not {hw.dsp}")


def generate(pipe: Pipeline, target: str = "all", out: Path | None = None,
             force: bool = False) -> Generated:
    """The code of the pipeline's design for one target (c, hls, verilog, vhdl) or ``all``;
    written to ``out/<target>/`` when ``out`` is given."""
    names = expand_targets(target)
    nl = pipe.netlist
    files = {t: render_target(nl, pipe.target_options, t) for t in names}  # all, then write
    g = Generated(pipe.design.hash, files, None, units_note(pipe))
    return g if out is None else g.write(out, force)


@dataclass(frozen=True)
class Verification:
    """Every (target, tool, vector set) run, and the ap_types headers the HLS C++ used."""

    results: tuple[SetResult, ...]
    ap_types: ApTypes | None = None

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    @property
    def steps(self) -> int:
        return sum(r.steps for r in self.results)

    def to_json(self, paths: bool = True) -> dict[str, Any]:
        """``paths``: name the headers' folder (False in files the main job writes, which
        hold no absolute path)."""
        out: dict[str, Any] = {"passed": self.passed,
                               "results": [r.to_json() for r in self.results]}
        if self.ap_types is not None:
            h = self.ap_types.to_json()
            out["ap_types"] = h if paths else {k: v for k, v in h.items() if k != "path"}
        return out

    def table(self) -> str:
        """One line per (target, tool, set): pass/FAIL, steps checked of the set's steps."""
        rows = [("result", "target", "tool", "set", "steps", "")]
        for r in self.results:
            steps = f"{r.steps}" if r.complete else f"{r.steps} of {r.total}"
            rows.append(("pass" if r.passed else "FAIL", r.target, r.tool, r.vector_set, steps,
                         "" if r.passed else r.message))
        lines = table(rows, "llllrl", gap=1)
        partial = sorted({r.tool for r in self.results if r.passed and not r.complete})
        if partial:
            lines.append(f"({', '.join(partial)}: the stress set in full and the first steps "
                         "of each scenario and directed set; the other simulators ran every "
                         "step; --full for all)")
        if self.ap_types is not None:
            lines.append(self.ap_types.line())
        return "\n".join(lines)


def verify(pipe: Pipeline, target: str = "all", vectors_dir: Path = DEFAULT_VECTORS,
           code_dir: Path | None = None, ap_types: Path | None = None, sanitize: bool = False,
           full: bool = False, log: Log = lambda s: None, netlist: str | None = None,
           yosys: str | None = None) -> Verification:
    """Build the targets (``all`` or one) with the real tools — the code generated afresh,
    or the folder ``code_dir`` holding ``<target>/`` — and prove them bit-exact on every set
    of ``vectors_dir``. ``netlist`` (``"xc7"`` or ``"ecp5"``, target ``verilog`` only):
    simulate the Verilog's synthesized netlist (gate level) instead, with the Yosys
    ``yosys`` (a name or path; default: the family's)."""
    from ..targets.verify import verify as run_verify

    names = expand_targets(target)
    if netlist is not None and names != ["verilog"]:
        raise UserError(f"--netlist simulates the synthesized Verilog; give the verilog "
                        f"target, not {target}")
    vectors_dir = Path(vectors_dir)
    if not vectors_dir.is_dir():
        raise UserError(f"{vectors_dir}: vector folder not found; run 'fxp-bilateral vectors' "
                        f"(writes {DEFAULT_VECTORS}) or pass --vectors DIR")
    headers = None
    if any(tb.needs_ap_types for n in names for tb in target_class(n).testbenches(sanitize)):
        headers = require_ap_types(ap_types)
    gate = None
    if netlist is not None:
        from ..targets.gatelevel import netlist_testbench

        gate = netlist_testbench(netlist, yosys)
    res = run_verify(pipe, names, vectors_dir, code_dir, ap_types, sanitize, full=full, log=log,
                     netlist=gate)
    return Verification(tuple(res), headers)
