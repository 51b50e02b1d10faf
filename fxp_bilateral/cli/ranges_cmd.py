"""``fxp-bilateral ranges``: range analysis and a proposed design ."""

from __future__ import annotations

from pathlib import Path

import click

from ..fileio import check_writable, write_atomic
from ..fixedpoint.design import parse_types_table
from ..netlist.dsp import dsp48e_total
from ..netlist.lowering import lower
from ..stages.ranges import proposal_toml, propose
from .options import config_option, force_option, get_pipeline


@click.command(short_help="Range analysis: propose an IWL per node, checked in fixed point.")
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
    pipe = get_pipeline(config_path)
    cfg = pipe.cfg
    if out is not None:
        check_writable(out, force)
    margin = margin_bits if margin_bits is not None else parse_types_table(
        cfg.types, pipe.graph, cfg.source).margin_bits
    p = propose(pipe, margin)
    text = proposal_toml(cfg, p, margin, None if out is None else out.parent)
    for line in text.splitlines():
        if line.startswith("#   "):
            click.echo(line[4:])
    click.echo(f"proposal checked in {p.iterations} fixed-point run(s): {p.overflows} overflows; "
               f"DSP48E {dsp48e_total(lower(p.design), cfg.params.hardware.const_mult)}")
    if out is not None:
        write_atomic(out, text, force=force)
        click.echo(f"wrote {out}")
