"""``fxp-bilateral optimize``: per-node word lengths, the cheapest design meeting the
tolerance."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .. import api
from ..explore.cost import COSTS
from ..fileio import check_writable
from .options import (
    ProgressBar,
    config_option,
    echo_err,
    force_option,
    get_pipeline,
    program,
    scale_options,
    selection_options,
    tolerance_option,
)


@click.command("optimize",
               short_help="Per-node word lengths: the cheapest design meeting the tolerance.")
@tolerance_option
@click.option("--cost", "cost_kind", type=click.Choice(COSTS), default="bits",
              show_default=True,
              help="What to minimise: the data nodes' bits, the DSP48E estimate, or the LUT "
                   "estimate (ties broken by bits).")
@selection_options
@config_option
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("optimized.toml"), show_default=True,
              help="Write the optimised design as a config (TOML).")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
@scale_options
@force_option
def optimize_cmd(tolerance: str | None, cost_kind: str, groups: tuple[str, ...],
                 nodes: tuple[str, ...], scenario: str, config_path: Path | None, out: Path,
                 as_json: bool, jobs: int, scheduler: str | None, force: bool) -> None:
    """Search per-node word lengths (IWLs from the float ranges) for the cheapest design that
    meets the tolerance on every scenario with zero overflows: start from the best uniform
    word length, evaluate every move of a round in one batch, take the best, repeat with
    steps of 4, 2 and 1 bits; then run the result on the stress set. Prints the cost and
    errors before and after, the saving against the best uniform word length, and the
    runtime; writes the design as a config for flow, generate and verify. Deterministic."""
    check_writable(out, force)
    pipe = get_pipeline(config_path)
    bar = ProgressBar("optimize", enabled=not as_json)
    try:
        res = api.optimize(pipe, tolerance, cost_kind, groups, nodes, scenario, jobs,
                           scheduler, bar, (lambda s: None) if as_json else echo_err)
    finally:
        bar.close()
    res.write_config(out, force=force)
    if as_json:
        click.echo(json.dumps({**res.to_json(), "out": str(out)}, indent=2))
        return
    click.echo(res.text())
    click.echo(f"wrote {out}; generate and verify it: {program()} flow --config {out} "
               "--out optimized --verify")
