"""Compiled simulation kernels, generated from the controller graph (SPEC §10).

The kernel source is rendered from ``templates/python/kernels.py.j2`` with the step code of
:mod:`fxp_bilateral.emit_py`, written to a cache folder and imported twice: once compiled with
numba (``@njit``, loop over steps inside, batch over ``prange``) and once as plain Python,
which runs the very same statements on Python integers — the exact path for designs whose
intermediates do not fit int64. Constants and fixed-point types are runtime arrays, so one
compiled kernel serves every parameter set and every design of a given graph structure.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from functools import cache
from pathlib import Path
from types import ModuleType

from . import __version__
from .emit_py import emit_step
from .graph import Graph
from .templating import render


def cache_dir() -> Path:
    """Where kernel sources and numba's cache live ($FXP_BILATERAL_CACHE or ~/.cache)."""
    env = os.environ.get("FXP_BILATERAL_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME",
                                                     Path.home() / ".cache")) / "fxp_bilateral"
    try:
        base.mkdir(parents=True, exist_ok=True)
        probe = base / ".probe"
        probe.write_text("")
        probe.unlink()
        return base
    except OSError:
        tmp = Path(tempfile.gettempdir()) / f"fxp_bilateral-{os.getuid()}"
        tmp.mkdir(parents=True, exist_ok=True)
        return tmp


def graph_signature(graph: Graph) -> str:
    """Hash of the graph's structure (names, ops, operands, I/O formats; not constant values)."""
    h = hashlib.sha256()
    for n in graph:
        io = f"{n.io.bits}:{n.io.float_quantize}" if n.io else ""
        h.update(f"{n.name}|{n.op.value}|{','.join(n.args)}|{n.prime}|{io};".encode())
    h.update(("out:" + ",".join(graph.outputs)).encode())
    return h.hexdigest()[:16]


def kernel_source(graph: Graph, dialect: str, compiled: bool) -> str:
    step = emit_step(graph, dialect)
    return render(
        "python/kernels.py.j2", version=__version__, graph_hash=graph_signature(graph),
        dialect=dialect, compiled=compiled, step=step,
        out_m="n_" + graph.outputs[0], out_s="n_" + graph.outputs[1])


_modules: dict[tuple[str, str, bool], ModuleType] = {}


def load_kernels(graph: Graph, dialect: str, compiled: bool = True) -> ModuleType:
    """The kernel module for this graph structure and dialect (cached per process)."""
    key = (graph_signature(graph), dialect, compiled)
    mod = _modules.get(key)
    if mod is not None:
        return mod
    src = kernel_source(graph, dialect, compiled)
    digest = hashlib.sha256(src.encode()).hexdigest()[:16]
    name = f"fxpb_kernel_{dialect}_{'nb' if compiled else 'py'}_{digest}"
    path = cache_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != src:
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(src)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    _modules[key] = mod
    return mod


@cache
def numba_threads() -> int:
    import numba

    return int(numba.get_num_threads())
