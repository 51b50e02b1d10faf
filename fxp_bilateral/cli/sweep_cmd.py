"""``fxp-bilateral sweep``: one word length for a set of nodes, judged closed loop."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .. import api
from ..explore.sweep import parse_wl_range
from ..fileio import check_png, check_writable, write_atomic
from .options import (
    ProgressBar,
    config_option,
    force_option,
    get_pipeline,
    scale_options,
    selection_options,
    tolerance_option,
)


@click.command("sweep",
               short_help="Word-length sweep: error, overflows and DSP48E per WL, closed loop.")
@click.option("--wl", "wl_spec", default="12:32", show_default=True, metavar="A:B[:STEP]",
              help="Word lengths to sweep (inclusive).")
@selection_options
@tolerance_option
@config_option
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write one row per WL and scenario (CSV).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the error against WL (PNG).")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
@scale_options
@force_option
def sweep_cmd(wl_spec: str, groups: tuple[str, ...], nodes: tuple[str, ...], scenario: str,
              tolerance: str | None, config_path: Path | None, csv_path: Path | None,
              plot_path: Path | None, as_json: bool, jobs: int, scheduler: str | None,
              force: bool) -> None:
    """Give the chosen nodes (default: every data node) each word length WL of the range,
    their IWL from the float ranges, and run every point on every scenario closed loop in
    fixed point, in one batch. Per point: the largest closed-loop position difference from
    the float reference (ADC LSB), the largest open-loop force difference (DAC LSB), the
    overflows and the DSP48E estimate; then the smallest WL meeting the tolerance. Columns
    and CSV fields: docs/reference.md."""
    wls = parse_wl_range(wl_spec)
    check_png(plot_path)
    for f in (csv_path, plot_path):
        if f is not None:
            check_writable(f, force)
    pipe = get_pipeline(config_path)
    n_scs = len(pipe.select(scenario))
    bar = ProgressBar("sweep", total=len(wls) * n_scs, enabled=not as_json)
    try:
        res = api.sweep(pipe, wls, groups, nodes, scenario, tolerance, jobs, scheduler, bar)
    finally:
        bar.close()
    if csv_path is not None:
        write_atomic(csv_path, res.csv_text(), force=force)
    if plot_path is not None:
        res.plot(plot_path)
    if as_json:
        click.echo(json.dumps(res.to_json(), indent=2))
        return
    click.echo(f"sweep of {len(res.nodes)} nodes over WL {wls[0]}..{wls[-1]} on "
               f"{', '.join(res.scenarios)}")
    click.echo(res.table())
    for f in (csv_path, plot_path):
        if f is not None:
            click.echo(f"wrote {f}")
