"""Loading a run is one pass down: the file is read once, parsed into ``Params`` once, the
controller's graph built once, the types resolved once and one ``Pipeline`` made, whatever
entry (the API, the CLI's options, the flow's comparison) leads there."""

from __future__ import annotations

import collections
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fxp_bilateral import api
from fxp_bilateral.pipeline import Pipeline, pipeline_for

#: the steps of the way in: (file of the package, function)
STEPS = [("config.py", "read_config_file"), ("config.py", "parse_config"),
         ("controllers/__init__.py", "build_graph"), ("load.py", "resolve_types"),
         ("pipeline.py", "__init__")]


@contextmanager
def counting() -> Iterator[collections.Counter[tuple[str, str]]]:
    """Calls of the steps, counted by code object (whatever name a module imported them
    under)."""
    seen: collections.Counter[tuple[str, str]] = collections.Counter()
    want = set(STEPS)

    def prof(frame: Any, event: str, arg: object) -> None:
        if event == "call":
            key = (frame.f_code.co_filename.replace("\\", "/").split("fxp_bilateral/")[-1],
                   frame.f_code.co_name)
            if key in want:
                seen[key] += 1

    old: Callable[..., Any] | None = sys.getprofile()
    sys.setprofile(prof)
    try:
        yield seen
    finally:
        sys.setprofile(old)


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "heavier.toml"
    path.write_text("[plant]\nm_m = 0.06\n")
    return path


def test_a_config_file_is_read_parsed_built_and_resolved_once(tmp_path: Path) -> None:
    path = _config(tmp_path)
    with counting() as seen:
        pipe = api.load(path)
        _ = pipe.design, pipe.netlist, pipe.target_options
    assert {s: seen[s] for s in STEPS} == {s: 1 for s in STEPS}


def test_another_controller_on_the_same_config_is_built_once(tmp_path: Path) -> None:
    pipe = api.load(_config(tmp_path))
    with counting() as seen:
        other = pipeline_for(pipe.cfg, "4ch")
        _ = other.design
    assert {s: seen[s] for s in STEPS} == {
        ("config.py", "read_config_file"): 0, ("config.py", "parse_config"): 0,
        ("controllers/__init__.py", "build_graph"): 1, ("load.py", "resolve_types"): 0,
        ("pipeline.py", "__init__"): 1}


def test_the_count_sees_a_second_pass(tmp_path: Path) -> None:
    """The checker, shown failing: a pipeline made again from the loaded config builds the
    graph a second time, and the count says so."""
    path = _config(tmp_path)
    with counting() as seen:
        pipe = api.load(path)
        _ = Pipeline(pipe.cfg).graph, pipe.graph
    assert seen[("controllers/__init__.py", "build_graph")] == 2
    assert seen[("pipeline.py", "__init__")] == 2
