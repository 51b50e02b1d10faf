"""``fxp-bilateral simulate``: closed-loop runs of the scenarios, float or fixed engine."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..api import simulate_report
from ..fileio import check_writable
from ..plot import fig7
from ..traces import trace_format, write_traces
from .options import config_option, force_option, get_pipeline


def format_table(report_json: dict) -> str:
    rows = [("scenario", "pos rms", "pos max", "F rms", "F contact", "peak f_e", "sat",
             "steps")]
    units = ("", "[um]", "[um]", "[mN]", "rms [mN]", "[N]", "", "")
    for name, m in report_json["scenarios"].items():
        rows.append((name, f"{m['pos_err_rms_um']:.2f}", f"{m['pos_err_max_um']:.1f}",
                     f"{m['force_err_rms_mN']:.2f}", f"{m['force_err_contact_rms_mN']:.2f}",
                     f"{m['peak_fe_N']:.3f}", str(m["saturated_steps"]), str(m["steps"])))
    widths = [max(len(r[i]) for r in rows + [units]) for i in range(len(rows[0]))]
    lines = ["  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in
                       enumerate(zip(r, widths, strict=True))) for r in [rows[0], units] + rows[1:]]
    return "\n".join(lines)


def format_fixed_extra(report_json: dict) -> str:
    lines = []
    for name, m in report_json["scenarios"].items():
        if "overflow_count" in m:
            lines.append(
                f"{name}: overflows {m['overflow_count']}, closed-loop position vs float "
                f"max {m['pos_diff_max_lsb']} ADC LSB, open-loop force vs float max "
                f"{m['fm_diff_max_lsb']}/{m['fs_diff_max_lsb']} DAC LSB (f_m/f_s)")
    return "\n".join(lines)


@click.command(short_help="Closed-loop runs of the scenarios and their metrics.")
@click.option("--scenario", default="all", show_default=True,
              help="Scenario name, or 'all'.")
@config_option
@click.option("--engine", type=click.Choice(["float", "fixed"]), default="float",
              show_default=True, help="float: the reference; fixed: bit-accurate controller.")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write a Fig. 7-style PNG (fixed engine: float overlaid).")
@click.option("--trace", "trace_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the time series (.csv or .npz).")
@force_option
def simulate(scenario: str, config_path: Path | None, engine: str, as_json: bool,
             plot_path: Path | None, trace_path: Path | None, force: bool) -> None:
    """Simulate the teleoperator in closed loop and print the metrics (docs/reference.md)."""
    pipe = get_pipeline(config_path)
    if trace_path is not None:
        trace_format(trace_path)
        check_writable(trace_path, force)
    if plot_path is not None:
        if plot_path.suffix.lower() != ".png":
            raise click.UsageError(f"{plot_path}: the plot is a PNG; give a .png file name")
        check_writable(plot_path, force)
    report = simulate_report(pipe, scenario, engine, log=lambda m: click.echo(m, err=True))
    data = report.to_json()
    if plot_path is not None:
        fig7(report.results, plot_path, overlay=report.reference,
             title=f"{engine} engine" + (" (black: float reference)" if report.reference
                                          else ""))
    if trace_path is not None:
        write_traces(trace_path, report.results, force=force)
    if as_json:
        click.echo(json.dumps(data, indent=2, sort_keys=False))
        return
    click.echo(format_table(data))
    extra = format_fixed_extra(data)
    if extra:
        click.echo(extra)
    if plot_path is not None:
        click.echo(f"wrote {plot_path}")
    if trace_path is not None:
        click.echo(f"wrote {trace_path}")
