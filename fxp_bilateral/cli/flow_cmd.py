"""``fxp-bilateral flow``: the main job on a configuration (default: the paper's)."""

from __future__ import annotations

from pathlib import Path

import click

from ..flow import run_flow
from .options import config_option, get_config


@click.command()
@config_option
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("build"), show_default=True,
              help="Output folder, replaced as a whole on each run.")
@click.option("--force", is_flag=True,
              help="Replace --out even if fxp-bilateral did not create it.")
def flow(config_path: Path | None, out: Path, force: bool) -> None:
    """Run the whole flow: float reference, Fig. 7, fixed point, vectors, code."""
    cfg = get_config(config_path)
    run_flow(cfg, out, force=force, log=lambda s: click.echo(s, err=True))
    click.echo(f"wrote {out}/")
