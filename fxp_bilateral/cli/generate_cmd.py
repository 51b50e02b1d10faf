"""``fxp-bilateral generate``: C, HLS C++, Verilog and VHDL from the templates."""

from __future__ import annotations

from pathlib import Path

import click

from .. import api
from .options import config_option, dsp_option, echo_err, get_pipeline


@click.command(short_help="Generate C, HLS C++, Verilog or VHDL of the design.")
@click.argument("target")
@config_option
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=api.DEFAULT_GENERATED, show_default=True,
              help="Output folder; each target goes to OUT/<target>/, replaced as a whole (the "
                   "committed generated/ is written only by 'fxp-bilateral regenerate').")
@dsp_option
@click.option("--force", is_flag=True,
              help="Replace OUT/<target> even if fxp-bilateral did not make it.")
def generate(target: str, config_path: Path | None, out: Path, dsp: int | None,
             force: bool) -> None:
    """Generate the code of the configured design (TARGET: c, hls, verilog, vhdl or all)."""
    g = api.generate(get_pipeline(config_path, dsp), target, out, force)
    if g.note:
        echo_err(f"note: {g.note}")
    click.echo(f"wrote {', '.join(f'{out}/{t}/' for t in g.targets)} (design {g.design_hash})")
