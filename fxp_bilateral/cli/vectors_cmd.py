"""``fxp-bilateral vectors``: golden vectors from the bit-accurate model ."""

from __future__ import annotations

from pathlib import Path

import click

from ..fileio import make_parent
from ..targets.vectors import render, sets_from_runs, write_vectors
from .options import config_option, get_pipeline


@click.command(short_help="Golden vectors of the design (scenarios and stress set).")
@config_option
@click.option("--scenario", default="all", show_default=True, help="Scenario name, or 'all'.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("build/vectors"), show_default=True,
              help="Output folder, replaced as a whole (the committed vectors/ of the default "
                   "design is written only by 'fxp-bilateral regenerate').")
@click.option("--force", is_flag=True, help="Replace --out even if fxp-bilateral did not make it.")
def vectors(config_path: Path | None, scenario: str, out: Path, force: bool) -> None:
    """Record each scenario's closed loop and the stress set as golden vectors."""
    pipe = get_pipeline(config_path)
    scs = pipe.select(scenario)
    d = pipe.design
    files = render(pipe.cfg, d, pipe.float_model, sets_from_runs(pipe.cfg, d,
                                                                  pipe.fixed_runs(scs)))
    make_parent(out)
    write_vectors(out, files, force=force)
    total = sum(len(b) for b in files.values())
    click.echo(f"wrote {out}/ ({len(files) - 1} sets, {total / 1e6:.1f} MB, design {d.hash})")


def register(cli: click.Group) -> None:
    cli.add_command(vectors)
