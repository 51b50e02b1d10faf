"""``fxp-bilateral design``: print the fixed-point design."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .. import api
from .options import config_option, get_pipeline


@click.command(short_help="Types, modes, ranges, margins, constants and DSP48E use.")
@config_option
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
def design(config_path: Path | None, as_json: bool) -> None:
    """Every node's type, modes, range and overflow margin; constants; DSP48E use."""
    rep = api.design(get_pipeline(config_path))
    click.echo(json.dumps(rep.to_json(), indent=2) if as_json else rep.text())
