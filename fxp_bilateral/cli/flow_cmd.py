"""``fxp-bilateral flow``: the main job on a configuration (default: the paper's)."""

from __future__ import annotations

from pathlib import Path

import click

from .. import api
from .options import config_option, echo_err, get_pipeline, program, tolerance_option


@click.command(short_help="The main job: reference, fixed point, vectors, C/HLS/Verilog/VHDL, "
                          "hardware report, verdict, report.html.")
@config_option
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("build"), show_default=True,
              help="Output folder, replaced as a whole on each run.")
@click.option("--force", is_flag=True,
              help="Replace --out even if fxp-bilateral did not create it.")
@click.option("--verify", "do_verify", is_flag=True,
              help="Also build the generated C, HLS C++, Verilog and VHDL with gcc, g++, "
                   "Verilator, Icarus and GHDL and run them on the vectors.")
@tolerance_option
def flow(config_path: Path | None, out: Path, force: bool, do_verify: bool,
         tolerance: str | None) -> None:
    """Run the main job: float reference and Fig. 7, fixed point against float, design
    report, golden vectors, C / HLS C++ / Verilog / VHDL, the hardware report (where Yosys
    is found), the verdict of the design against the tolerance, and report.html (one page
    of it all).

    Exit status: 0 the design meets the tolerance (and, with --verify, every target is
    bit-exact); 1 a generated target failed its vectors; 2 bad input or a missing tool;
    3 the design fails the tolerance (its outputs are written, marked failing)."""
    pipe = get_pipeline(config_path)
    res = api.flow(pipe, out, force=force, verify=do_verify, tolerance=tolerance, log=echo_err)
    click.echo(res.summary)
    click.echo(f"wrote {out}/ (one page of it all: {out}/report.html)")
    if not res.ok:
        click.echo(f"MISMATCH: the generated code failed its vectors (see {out}/verify.json)")
        raise SystemExit(1)
    if not res.verdict.ok:
        click.echo(f"FAILING design: outside the tolerance (see {out}/verdict.json); exit 3")
        raise SystemExit(3)
    if not do_verify:
        cfg_arg = f" --config {config_path}" if config_path else ""
        click.echo(f"verify the generated code: {program()} verify all{cfg_arg} --vectors "
                   f"{out}/vectors --code {out}/generated")
