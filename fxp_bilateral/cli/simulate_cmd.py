"""``fxp-bilateral simulate``: closed-loop runs of the scenarios, float or fixed engine."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .. import api
from ..errors import UserError
from ..fileio import check_png, check_writable
from ..stages.simulation import ENGINES, check_nodes
from ..traces import trace_format
from .options import (
    config_option,
    echo_err,
    force_option,
    get_pipeline,
    tolerance_option,
)


@click.command(short_help="Closed-loop runs of the scenarios and their metrics.")
@click.option("--scenario", default="all", show_default=True,
              help="Scenario name, or 'all'.")
@config_option
@click.option("--engine", type=click.Choice(ENGINES), default="float",
              show_default=True, help="float: the reference; fixed: bit-accurate controller.")
@tolerance_option
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write a Fig. 7-style PNG (fixed engine: float overlaid).")
@click.option("--trace", "trace_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the time series (.csv or .npz).")
@click.option("--node", "nodes", multiple=True, metavar="NAME",
              help="With --trace: also record this internal node at every step (fixed "
                   "engine: and the float controller's on the same ADC codes); repeatable.")
@force_option
def simulate(scenario: str, config_path: Path | None, engine: str, tolerance: str | None,
             as_json: bool, plot_path: Path | None, trace_path: Path | None,
             nodes: tuple[str, ...], force: bool) -> None:
    """Simulate the teleoperator in closed loop and print the metrics (docs/reference.md).

    The fixed engine is compared with the float reference and judged against the tolerance:
    exit status 3 when the design fails it (figures outside marked), 0 when it meets it. A
    scenario whose positions leave the ADC range is warned about (and fails the verdict)."""
    pipe = get_pipeline(config_path)
    if nodes and trace_path is None:
        raise UserError("--node records into the trace file: give --trace F.csv (or .npz)")
    check_nodes(pipe.graph, nodes)
    if trace_path is not None:
        trace_format(trace_path)
        check_writable(trace_path, force)
    check_png(plot_path)
    if plot_path is not None:
        check_writable(plot_path, force)
    sim = api.simulate(pipe, scenario, engine, tolerance, log=echo_err)
    for w in sim.warnings():
        echo_err(f"warning: {w}")
    written = sim.plot(plot_path, force=force) if plot_path is not None else []
    if trace_path is not None:
        sim.write_traces(trace_path, force=force, nodes=nodes)
    if as_json:
        click.echo(json.dumps(sim.to_json(), indent=2))
    else:
        click.echo(sim.table())
        for f in (*written, trace_path):
            if f is not None:
                click.echo(f"wrote {f}")
    if sim.verdict is not None and not sim.verdict.ok:
        raise SystemExit(3)
