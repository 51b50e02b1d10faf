"""``fxp-bilateral vectors``: golden vectors from the bit-accurate model (SPEC §6)."""

from __future__ import annotations

from pathlib import Path

import click

from ..api import select_scenarios
from ..fixed_run import design_for
from ..vectors import record_sets, render, write_vectors
from .options import config_option, get_config


@click.command()
@config_option
@click.option("--scenario", default="all", show_default=True, help="Scenario name, or 'all'.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("vectors"),
              show_default=True, help="Output folder, replaced as a whole.")
@click.option("--force", is_flag=True, help="Replace --out even if fxp-bilateral did not make it.")
def vectors(config_path: Path | None, scenario: str, out: Path, force: bool) -> None:
    """Record each scenario's closed loop and the stress set as golden vectors."""
    cfg = get_config(config_path)
    scs = select_scenarios(cfg, scenario)
    d = design_for(cfg)
    files = render(cfg, d, record_sets(cfg, d, scs))
    write_vectors(out, files, force=force)
    total = sum(len(b) for b in files.values())
    click.echo(f"wrote {out}/ ({len(files) - 1} sets, {total / 1e6:.1f} MB, design {d.hash})")


def register(cli: click.Group) -> None:
    cli.add_command(vectors)
