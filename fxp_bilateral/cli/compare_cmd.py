"""``fxp-bilateral compare``: controllers side by side (Fig. 7 layout and a metrics table)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .. import api
from ..fileio import check_png, check_writable, write_with
from .options import config_option, force_option, get_pipeline


@click.command("compare", short_help="Controllers side by side: Fig. 7 overlay and a metrics "
                                     "table.")
@config_option
@click.option("--controllers", "names", default="smc,4ch", show_default=True,
              metavar="A,B,...", help="Controllers to compare: built-in names or "
                                       "path/to/module.py:build, comma-separated.")
@click.option("--scenario", default="all", show_default=True, help="Scenario name, or 'all'.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the overlay figure (PNG).")
@click.option("--json", "as_json", is_flag=True, help="Print the comparison as JSON.")
@force_option
def compare_cmd(config_path: Path | None, names: str, scenario: str, plot_path: Path | None,
                as_json: bool, force: bool) -> None:
    """Run each controller's default design (fixed point, closed loop) on the scenarios and
    compare position error, force error in contact, peak forces, DSP48E and word lengths."""
    check_png(plot_path)
    if plot_path is not None:
        check_writable(plot_path, force)
    cmp = api.compare(get_pipeline(config_path), names.split(","), scenario)
    if plot_path is not None:
        write_with(plot_path, cmp.plot, force=force)
    if as_json:
        click.echo(json.dumps(cmp.to_json(), indent=2))
    else:
        click.echo(cmp.table())
        if plot_path is not None:
            click.echo(f"wrote {plot_path}")
