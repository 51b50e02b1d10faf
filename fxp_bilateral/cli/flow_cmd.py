"""``fxp-bilateral flow``: the main job on a configuration (default: the paper's)."""

from __future__ import annotations

from pathlib import Path

import click

from ..flow import run_flow
from .options import config_option, get_pipeline


@click.command(short_help="The main job: float reference, fixed point, design, vectors, code.")
@config_option
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("build"), show_default=True,
              help="Output folder, replaced as a whole on each run.")
@click.option("--force", is_flag=True,
              help="Replace --out even if fxp-bilateral did not create it.")
@click.option("--verify", "do_verify", is_flag=True,
              help="Also build the generated C, HLS C++, Verilog and VHDL with gcc, g++, "
                   "Verilator, Icarus and GHDL and run them on the vectors.")
def flow(config_path: Path | None, out: Path, force: bool, do_verify: bool) -> None:
    """Run the main job: float reference and Fig. 7, fixed point, design, vectors, code."""
    res = run_flow(get_pipeline(config_path), out, force=force,
                   log=lambda s: click.echo(s, err=True), verify=do_verify)
    click.echo(res.summary)
    click.echo(f"wrote {out}/")
    if not res.ok:
        click.echo(f"MISMATCH: the generated code failed its vectors (see {out}/verify.json)")
        raise SystemExit(1)
    if not do_verify:
        cfg_arg = f" --config {config_path}" if config_path else ""
        click.echo(f"verify the generated code: fxp-bilateral verify all{cfg_arg} --vectors "
                   f"{out}/vectors --code {out}/generated")
