"""``fxp-bilateral ranges``: range analysis and a proposed design (SPEC §8)."""

from __future__ import annotations

from pathlib import Path

import click

from ..design import parse_types_table
from ..fileio import check_writable, write_atomic
from ..ranges import proposal_toml, propose
from .options import config_option, force_option, get_config


@click.command()
@config_option
@click.option("--margin-bits", type=click.IntRange(0, 32), default=None,
              help="Headroom bits over the float ranges (default: [types.default] "
                   "margin_bits, else 1).")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the proposed design as a config file (TOML).")
@force_option
def ranges(config_path: Path | None, margin_bits: int | None, out: Path | None,
           force: bool) -> None:
    """Run the float scenarios, propose an IWL per node, check it in fixed point."""
    cfg = get_config(config_path)
    if out is not None:
        check_writable(out, force)
    from ..controller import build_graph

    margin = margin_bits if margin_bits is not None else parse_types_table(
        cfg.types, build_graph(cfg.params), cfg.source).margin_bits
    p = propose(cfg, margin)
    text = proposal_toml(cfg, p, margin)
    for line in text.splitlines():
        if line.startswith("#   "):
            click.echo(line[4:])
    click.echo(f"proposal checked in {p.iterations} fixed-point run(s): {p.overflows} overflows; "
               f"DSP48E {p.design.dsp48e_total}")
    if out is not None:
        write_atomic(out, text, force=force)
        click.echo(f"wrote {out}")


def register(cli: click.Group) -> None:
    cli.add_command(ranges)
