"""``fxp-bilateral generate``: C / HLS C++ (and HDL) from the templates."""

from __future__ import annotations

from pathlib import Path

import click

from ..targets.writer import expand_targets, write_targets
from .options import config_option, dsp_option, get_pipeline


@click.command(short_help="Generate C, HLS C++, Verilog or VHDL of the design.")
@click.argument("target")
@config_option
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("build/generated"), show_default=True,
              help="Output folder; each target goes to OUT/<target>/, replaced as a whole (the "
                   "committed generated/ is written only by 'fxp-bilateral regenerate').")
@dsp_option
@click.option("--force", is_flag=True,
              help="Replace OUT/<target> even if fxp-bilateral did not make it.")
def generate(target: str, config_path: Path | None, out: Path, dsp: int | None,
             force: bool) -> None:
    """Generate the code of the configured design (TARGET: c, hls, verilog, vhdl or all)."""
    pipe = get_pipeline(config_path, dsp)
    d = pipe.design
    targets = expand_targets(target)
    write_targets(pipe.netlist, pipe.target_options, targets, out, force=force)
    click.echo(f"wrote {', '.join(f'{out}/{t}/' for t in targets)} (design {d.hash})")


def register(cli: click.Group) -> None:
    cli.add_command(generate)
