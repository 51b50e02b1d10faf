"""``fxp-bilateral vectors``: golden vectors from the bit-accurate model (SPEC §6)."""

from __future__ import annotations

from pathlib import Path

import click

from ..targets.vectors import render, sets_from_runs, write_vectors
from .options import config_option, get_pipeline


@click.command()
@config_option
@click.option("--scenario", default="all", show_default=True, help="Scenario name, or 'all'.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("vectors"),
              show_default=True, help="Output folder, replaced as a whole.")
@click.option("--force", is_flag=True, help="Replace --out even if fxp-bilateral did not make it.")
def vectors(config_path: Path | None, scenario: str, out: Path, force: bool) -> None:
    """Record each scenario's closed loop and the stress set as golden vectors."""
    pipe = get_pipeline(config_path)
    scs = pipe.select(scenario)
    d = pipe.design
    files = render(pipe.cfg, d, pipe.float_model, sets_from_runs(pipe.cfg, d,
                                                                  pipe.fixed_runs(scs)))
    write_vectors(out, files, force=force)
    total = sum(len(b) for b in files.values())
    click.echo(f"wrote {out}/ ({len(files) - 1} sets, {total / 1e6:.1f} MB, design {d.hash})")


def register(cli: click.Group) -> None:
    cli.add_command(vectors)
