"""``fxp-bilateral config init FILE``: write the full default configuration."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click

from ..config import config_to_toml
from ..controllers import controller_info
from ..fileio import write_atomic
from .options import config_option, controller_option, force_option, get_config


@click.group(short_help="Write the full default configuration, or print the effective one.")
def config() -> None:
    """Configuration files."""


@config.command("init")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@force_option
@controller_option
def init(file: Path, force: bool) -> None:
    """Write the full default configuration (the paper's parameters) to FILE."""
    cfg = get_config(None)
    cfg = dataclasses.replace(cfg, types=controller_info(cfg.params.controller.name).rules)
    text = config_to_toml(cfg, header=(
        "fxp-bilateral configuration: the built-in default (paper Tables 1-2, Fig. 7).\n"
        "Every key may be changed; delete the keys you keep at their defaults.\n"
        "[types] holds the default design rules: IWLs are derived from the float ranges of\n"
        "the scenarios (for these parameters: the built-in default design). Explicit\n"
        "per-node types go to [types.nodes]; 'fxp-bilateral ranges --out F' writes them all."),
        folder=file.parent)
    write_atomic(file, text, force=force)
    click.echo(f"wrote {file}")


@config.command("show")
@config_option
def show(config_path: Path | None) -> None:
    """Print the effective configuration (defaults merged with --config)."""
    click.echo(config_to_toml(get_config(config_path)), nl=False)
