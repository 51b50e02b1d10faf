"""``fxp-bilateral vectors``: golden vectors from the bit-accurate model."""

from __future__ import annotations

from pathlib import Path

import click

from .. import api
from .options import config_option, get_pipeline


@click.command(short_help="Golden vectors of the design (scenarios, stress and directed sets).")
@config_option
@click.option("--scenario", default="all", show_default=True, help="Scenario name, or 'all'.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=api.DEFAULT_VECTORS, show_default=True,
              help="Output folder, replaced as a whole (verify reads it by default; the "
                   "committed vectors/ of the default design is written only by "
                   "'fxp-bilateral regenerate').")
@click.option("--force", is_flag=True, help="Replace --out even if fxp-bilateral did not make it.")
def vectors(config_path: Path | None, scenario: str, out: Path, force: bool) -> None:
    """Record each scenario's closed loop, the stress set and the directed set as golden
    vectors, and print their coverage: per cell that can overflow the steps it saturated
    or wrapped above and below its range, per Boolean the steps true and false (a side the
    range analysis proves impossible: unreachable); the directed set is searched for the
    sides the others leave uncovered."""
    v = api.vectors(get_pipeline(config_path), scenario, out, force)
    click.echo(f"wrote {out}/ ({len(v.sets)} sets, {v.total_bytes / 1e6:.1f} MB, design "
               f"{v.design_hash})")
    click.echo(v.coverage.summary())
