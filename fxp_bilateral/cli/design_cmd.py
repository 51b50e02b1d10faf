"""``fxp-bilateral design``: print the fixed-point design."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..fixedpoint.report import design_report, format_design
from .options import config_option, get_pipeline


@click.command(short_help="Types, modes, ranges, margins, constants and DSP48E use.")
@config_option
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
def design(config_path: Path | None, as_json: bool) -> None:
    """Every node's type, modes, range and overflow margin; constants; DSP48E use."""
    rep = design_report(get_pipeline(config_path))
    if as_json:
        click.echo(json.dumps(rep, indent=2))
    else:
        click.echo(format_design(rep))


def register(cli: click.Group) -> None:
    cli.add_command(design)
