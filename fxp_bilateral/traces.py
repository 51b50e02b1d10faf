"""Time-series output of closed-loop runs: CSV or NPZ (by extension), deterministic bytes."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .engines.sim import PHYS_FIELDS, RunResult
from .errors import UserError
from .fileio import write_with

#: the physical trace's fields with their units in the name (as t_s, f_m_N)
PHYS_COLUMNS = {"x_m": "x_m_m", "x_s": "x_s_m", "f_h": "f_h_N", "f_e": "f_e_N",
                "v_m": "v_m_m_per_s", "v_s": "v_s_m_per_s"}
#: CSV columns: scenario, step, time [s], ADC codes, DAC codes, applied forces [N], then the
#: plant at t_k: positions [m], hand and wall forces [N], velocities [m/s]
TRACE_COLUMNS = ("scenario", "step", "t_s", "code_m", "code_s", "dac_m", "dac_s",
                 "f_m_N", "f_s_N") + tuple(PHYS_COLUMNS[f] for f in PHYS_FIELDS)


def trace_format(path: Path) -> str:
    ext = Path(path).suffix.lower()
    if ext not in (".csv", ".npz"):
        raise UserError(f"{path}: unknown trace format '{ext}'; use a .csv or .npz file name")
    return ext[1:]


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Like numpy.savez, but with fixed zip timestamps so equal data give equal bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arrays[name]),
                                      allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


def write_traces(path: Path, results: Sequence[RunResult], force: bool = False,
                 nodes: Mapping[tuple[str, int], Mapping[str, np.ndarray]] | None = None
                 ) -> None:
    """The runs' time series (docs/reference.md); ``nodes``: per run key, named internal
    node columns (real values, one per step) after the plant's."""
    fmt = trace_format(path)
    extra = [c for c in (nodes or {}).get(results[0].key, {})] if results else []
    several = any(r.axis for r in results)  # several axis pairs: scenario/axisK

    def label(r: RunResult) -> str:
        return f"{r.name}/axis{r.axis}" if several else r.name

    def write(tmp: Path) -> None:
        if fmt == "npz":
            arrays: dict[str, np.ndarray] = {}
            for r in results:
                assert r.codes is not None and r.dac is not None and r.phys is not None
                lsb_f = r.run.params.LSB_f
                arrays[f"{label(r)}/t_s"] = np.arange(r.steps) * r.run.params.controller.Ts
                arrays[f"{label(r)}/codes"] = r.codes
                arrays[f"{label(r)}/dac"] = r.dac
                arrays[f"{label(r)}/f_applied_N"] = r.dac * lsb_f
                for i, f in enumerate(PHYS_FIELDS):
                    arrays[f"{label(r)}/{PHYS_COLUMNS[f]}"] = r.phys[:, i]
                for c in extra:
                    arrays[f"{label(r)}/node_{c}"] = nodes[r.key][c]  # type: ignore[index]
            write_npz(tmp, arrays)
            return
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(",".join(TRACE_COLUMNS + tuple(f"node_{c}" for c in extra)) + "\n")
            for r in results:
                assert r.codes is not None and r.dac is not None and r.phys is not None
                Ts, lsb_f = r.run.params.controller.Ts, r.run.params.LSB_f
                n = r.steps
                k = np.arange(n)
                cols = [nodes[r.key][c] for c in extra]  # type: ignore[index]
                num = np.column_stack([k, k * Ts, r.codes, r.dac, r.dac * lsb_f, r.phys,
                                       *cols])
                fmts = ["%d", "%.6f", "%d", "%d", "%d", "%d", "%.9g", "%.9g"] + \
                    ["%.9g"] * len(PHYS_FIELDS) + ["%.17g"] * len(extra)
                buf = io.StringIO()
                np.savetxt(buf, num, fmt=",".join(fmts))
                prefix = label(r) + ","
                fh.write("".join(prefix + line + "\n" for line in buf.getvalue().splitlines()))

    write_with(path, write, force=force)
