"""The Jinja2 environment shared by every generator (STYLE: StrictUndefined, trim/lstrip)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import jinja2


def templates_dir() -> Path:
    """``templates/`` of the repo, or its copy inside an installed wheel."""
    here = Path(__file__).resolve().parent
    for cand in (here / "_templates", here.parent / "templates"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError("fxp_bilateral templates not found (broken installation)")


@cache
def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates_dir())),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def render(name: str, **context: object) -> str:
    return environment().get_template(name).render(**context)
