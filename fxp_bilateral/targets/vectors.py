"""Golden test vectors from the bit-accurate model.

One plain-text file per set, one line per control period, fields separated by a space::

    <input codes> <output codes> flags

in the graph's order of inputs and outputs (``meta.json`` lists them as ``columns``):
decimal ADC input codes, the expected decimal DAC output codes and the sticky overflow flags
after that step as a hexadecimal number without leading zeros (bit j = the j-th quantized node
of the graph, in the order ``meta.json`` lists as ``flag_nodes``; the same order on every
target). C reads the fields with ``fscanf("%d")`` and ``"%s"``, Verilog with ``$fscanf``,
VHDL with ``textio.read`` and a small hex parser.

Scenario sets are recorded from the closed-loop fixed-point run of the scenario; the
``stress`` set is the controller in open loop on seeded random and extreme input codes
(full-scale steps, ±32768/32767 jumps, long holds at the rails), so that saturation and
overflow paths and the flags are exercised; the ``directed`` set (open loop too) is searched
for the sides the others leave uncovered (:mod:`.coverage`, :mod:`.directed`). ``meta.json``
holds the coverage of all the sets, the config and types with
their hashes, step counts, SHA-256 checksums of the data files, the package and numpy versions,
and the float reference's statistics on the same inputs (max/RMS in DAC LSB).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..config import Config, config_hash, config_to_toml
from ..engines.differences import code_diff_max, code_diff_rms
from ..engines.sim import FloatController, RunResult, open_loop
from ..engines.stimulus import STRESS_SEED
from ..engines.stimulus import stress_codes as stress_codes  # meta.json names it here
from ..errors import UserError
from ..fileio import write_folder
from ..fixedpoint.design import Design
from .coverage import Coverage, coverage
from .directed import directed_sets
from .vector_check import check_sets
from .vector_set import VectorSet

META = "meta.json"
STRESS = "stress"
DIRECTED = "directed"
#: the kinds of open-loop sets (short: every simulator runs them in full)
OPEN_LOOP = ("stress", "directed")
def sets_from_runs(cfg: Config, design: Design, runs: Sequence[RunResult],
                   stress: bool = True, directed: bool = True) -> list[VectorSet]:
    """Vector sets from recorded fixed closed-loop runs (every axis of a scenario in one
    set), plus the stress set (axis k: the stress codes of seed + k), plus (``directed``)
    the directed set for the sides the others leave uncovered (:mod:`.directed`; none when
    nothing is left or the search finds none)."""
    by: dict[str, list[VectorSet]] = {}
    for r in runs:
        assert r.codes is not None and r.dac is not None
        by.setdefault(r.name, []).append(VectorSet(
            r.name, "closed-loop", r.codes, r.dac, r.overflow_first.copy(),
            r.overflow_counts.copy()))
    sets = [dataclasses.replace(v[0], axes=tuple(v[1:])) for v in by.values()]
    if stress:
        n = cfg.params.axes.n
        codes = [stress_codes(bits=cfg.params.sensors.adc_bits, seed=STRESS_SEED + k)
                 for k in range(n)]
        out, OC, OF, _ = open_loop(design, codes, axes=range(n))  # axis k: its constants
        per = [VectorSet(STRESS, "stress", codes[k], out[k], OF[k], OC[k]) for k in range(n)]
        sets.append(dataclasses.replace(per[0], axes=tuple(per[1:])))
    if directed:
        sets += directed_vector_sets(cfg, design, sets)
    return sets


def set_coverage(design: Design, sets: Sequence[VectorSet]) -> Coverage:
    """The coverage of vector sets (every axis of every set, axis k its constants)."""
    every = [(k, v) for s in sets for k, v in enumerate(s.every_axis)]
    return coverage(design, [v.codes for _, v in every], [k for k, _ in every])


def directed_vector_sets(cfg: Config, design: Design, sets: Sequence[VectorSet]
                         ) -> list[VectorSet]:
    """The directed sets (open loop, each from reset, the same codes on every axis) for what
    ``sets`` leave uncovered: ``directed``, ``directed2`` … (none when nothing is left)."""
    missing = set_coverage(design, sets).uncovered()
    n = cfg.params.axes.n
    out_sets = []
    for i, (codes, _) in enumerate(directed_sets(design, missing,
                                                 cfg.params.sensors.adc_bits, n)):
        name = DIRECTED if i == 0 else f"{DIRECTED}{i + 1}"
        out, OC, OF, _ = open_loop(design, [codes] * n, axes=range(n))
        per = [VectorSet(name, "directed", codes, out[k], OF[k], OC[k]) for k in range(n)]
        out_sets.append(dataclasses.replace(per[0], axes=tuple(per[1:])))
    return out_sets


def metadata(cfg: Config, design: Design, float_model: FloatController,
             sets: Sequence[VectorSet], texts: dict[str, str]) -> dict[str, Any]:
    every = [v for s in sets for v in s.every_axis]
    axes = [k for s in sets for k in range(len(s.every_axis))]
    cov = set_coverage(design, sets)
    float_dac, _, _, _ = open_loop(float_model, [v.codes for v in every], axes=axes)
    by_set: dict[str, list[np.ndarray]] = {}
    for v, fd in zip(every, float_dac, strict=True):
        by_set.setdefault(v.name, []).append(fd)
    out_sets: dict[str, Any] = {}
    for s in sets:
        data = texts[s.name].encode()
        fds = by_set[s.name]
        vs = s.every_axis
        counts = np.sum([v.overflow_counts for v in vs], axis=0)
        entry: dict[str, Any] = {
            "file": f"{s.name}.txt", "kind": s.kind, "steps": s.steps,
            "sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data),
            "overflow_counts": {n.name: int(c) for n, c in
                                zip(design.graph.quantized, counts, strict=True) if c},
            "float_reference": {
                "fm_diff_max_lsb": max(code_diff_max(v.dac[:, 0], fd[:, 0])
                                       for v, fd in zip(vs, fds, strict=True)),
                "fs_diff_max_lsb": max(code_diff_max(v.dac[:, 1], fd[:, 1])
                                       for v, fd in zip(vs, fds, strict=True)),
                "fm_diff_rms_lsb": max(round(code_diff_rms(v.dac[:, 0], fd[:, 0]), 6)
                                       for v, fd in zip(vs, fds, strict=True)),
                "fs_diff_rms_lsb": max(round(code_diff_rms(v.dac[:, 1], fd[:, 1]), 6)
                                       for v, fd in zip(vs, fds, strict=True)),
            },
        }
        if s.axes:
            entry["axes"] = len(vs)
        if s.kind == "closed-loop":
            sc0 = cfg.params.scenario(s.name)
            per = [{"K_h": sc.K_h, "B_h": sc.B_h, "x_w": sc.x_w, "K_e": sc.K_e, "B_e": sc.B_e,
                    "noise_lsb": sc.noise_lsb, "seed": sc.seed,
                    "trajectory": [[d, "hold" if x is None else x] for d, x in sc.trajectory]}
                   for sc in (sc0.axis(k) for k in range(len(vs)))]
            entry["scenario"] = per[0] if len(per) == 1 else per  # several axes: each axis
        elif s.kind == "directed":
            entry["directed"] = {"generator": "fxp_bilateral.targets.directed.directed_codes",
                                 "for": "the sides the other sets leave uncovered (coverage)"}
        else:
            entry["stress"] = {"generator": "fxp_bilateral.targets.vectors.stress_codes",
                               "seed": STRESS_SEED}
        out_sets[s.name] = entry
    return {
        "format": "fxp-bilateral vectors 1",
        "columns": [*(n.name for n in design.graph.inputs), *design.graph.outputs, "flags"],
        "flags": "hex, bit j = flag_nodes[j] overflowed at or before this step (sticky)",
        "generator": f"fxp-bilateral {__version__}",
        "numpy_version": np.__version__,
        "design_hash": design.hash,
        "config_hash": config_hash(cfg),
        "flag_nodes": [n.name for n in design.graph.quantized],
        "types": {n["name"]: {k: v for k, v in n.items() if k != "name"}
                  for n in design.canonical()},
        "config": config_to_toml(cfg),
        "sets": out_sets,
        "coverage": cov.to_json(),
        "coverage_uncovered": cov.uncovered(),
        **({"axes": cfg.params.axes.n} if cfg.params.axes.n > 1 else {}),
    }


def render(cfg: Config, design: Design, float_model: FloatController,
           sets: Sequence[VectorSet]) -> dict[str, bytes]:
    """All files of a vector folder, name → bytes (deterministic), once the sets are held
    against the node-by-node reference and the table interpreter (:mod:`.vector_check`)."""
    check_sets(design, sets)
    texts = {s.name: s.text() for s in sets}
    meta = metadata(cfg, design, float_model, sets, texts)
    files = {f"{n}.txt": t.encode() for n, t in texts.items()}
    files[META] = (json.dumps(meta, indent=1, sort_keys=True) + "\n").encode()
    return files


def write_vectors(out: Path, files: dict[str, bytes], force: bool = False) -> None:
    write_folder(out, files, force=force)


# --------------------------------------------------------------------------------------
# reading (for verify)
# --------------------------------------------------------------------------------------

def read_meta(folder: Path) -> dict[str, Any]:
    f = Path(folder) / META
    try:
        meta = json.loads(f.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{f}: vector metadata not found; give a folder written by "
                        "'fxp-bilateral vectors'") from None
    except (OSError, ValueError) as e:
        raise UserError(f"{f}: malformed vector metadata ({e.__class__.__name__}); "
                        "regenerate the vectors") from None
    if not isinstance(meta, dict) or meta.get("format") != "fxp-bilateral vectors 1" or \
            not isinstance(meta.get("sets"), dict):
        raise UserError(f"{f}: not fxp-bilateral vector metadata; regenerate the vectors")
    return meta


def check_vector_files(folder: Path, meta: dict[str, Any]) -> None:
    """Every data file exists and matches its checksum (a one-line error otherwise)."""
    for name, s in meta["sets"].items():
        try:
            f = Path(folder) / s["file"]
            data = f.read_bytes()
        except (KeyError, TypeError):
            raise UserError(f"{folder}/{META}: set '{name}' is malformed; regenerate") from None
        except FileNotFoundError:
            raise UserError(f"{f}: vector file missing; regenerate the vectors") from None
        if hashlib.sha256(data).hexdigest() != s.get("sha256"):
            raise UserError(f"{f}: checksum differs from {META} (file changed or truncated); "
                            "regenerate the vectors")
