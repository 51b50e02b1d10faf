"""``fxp-bilateral regenerate``: refresh the committed generated/ and vectors/."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import UserError
from ..regenerate import regenerate as do_regenerate
from ..regenerate import stale_files


@click.command(short_help="Rewrite the committed generated/ and vectors/ (repo root).")
@click.option("--root", type=click.Path(file_okay=False, path_type=Path), default=Path("."),
              show_default=True, help="The repository root (holds generated/ and vectors/).")
@click.option("--check", is_flag=True, help="Only list stale files; exit 1 if any.")
def regenerate(root: Path, check: bool) -> None:
    """Rewrite generated/ and vectors/ of the default design from the current code."""
    if not (root / "pyproject.toml").is_file() or not (root / "fxp_bilateral").is_dir():
        raise UserError(f"{root}: not the fxp_bilateral repository root; pass --root")
    if check:
        bad = stale_files(root)
        for rel in bad:
            click.echo(f"stale: {rel}")
        if bad:
            click.echo("run: fxp-bilateral regenerate")
            raise SystemExit(1)
        click.echo("generated/ and vectors/ are up to date")
        return
    do_regenerate(root)
    click.echo(f"wrote {root}/generated/ and {root}/vectors/")
