"""``fxp-bilateral analyze``: is the design that will run still stable and transparent?"""

from __future__ import annotations

import json
from pathlib import Path

import click

from .. import api
from ..fileio import check_png, check_writable, write_atomic, write_with
from .options import config_option, force_option, get_pipeline


@click.command(short_help="Sampled-data analysis of the quantized controller: eigenvalues, "
                          "stiffness map, hybrid matrix, Llewellyn, limit cycles.")
@config_option
@click.option("--exact", is_flag=True,
              help="Linear model with the constants at their exact values (default: as the "
                   "design quantizes them).")
@click.option("--narrow-wl", "narrow_wl", type=click.IntRange(2, 64), default=22,
              show_default=True, metavar="WL",
              help="Also look for limit cycles in the design with every data node at WL "
                   "bits (as sweep builds it).")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the analysis as JSON to this file.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write the stiffness map (PNG).")
@click.option("--bode", "bode_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Write |Z_t/Z_e|, Llewellyn's η and Re h11 against "
                                 "frequency (PNG).")
@force_option
def analyze(config_path: Path | None, exact: bool, narrow_wl: int, as_json: bool,
            out: Path | None, plot_path: Path | None, bode_path: Path | None,
            force: bool) -> None:
    """The controller's discrete state-space model read from its dataflow graph (constants as
    quantized, or --exact), closed with the plant sampled at Ts (zero-order hold), the hand
    and each scenario's wall: closed-loop eigenvalues; the largest stable wall stiffness for
    B_e from 0 to 20 N·s/m, with 0 and 1 period of delay, with the observers and with ideal
    force sensing; the hybrid matrix h(jω) (paper eq. 12), the transmitted impedance Z_t
    (eq. 14) for each wall and Llewellyn's η(ω) (eq. 15); and the fixed-point closed loop at
    rest from a small offset: limit cycles and dead bands. Keys: docs/reference.md."""
    check_png(plot_path, "--plot")
    check_png(bode_path, "--bode")
    for f in (out, plot_path, bode_path):
        if f is not None:
            check_writable(f, force)
    pipe = get_pipeline(config_path)
    if pipe.cfg.params.axes.n > 1:  # per axis; the figures: axis 0's
        every = api.analyze_axes(pipe, exact=exact, narrow_wl=narrow_wl)
        a = every[0]
        data: dict[str, object] = every.to_json()
        text = every.format()
    else:
        a = api.analyze(pipe, exact=exact, narrow_wl=narrow_wl)
        data, text = a.to_json(), a.format()
    if out is not None:
        write_atomic(out, json.dumps(data, indent=2) + "\n", force=force)
    if plot_path is not None:
        write_with(plot_path, a.plot_stiffness, force=force)
    if bode_path is not None:
        write_with(bode_path, a.plot_transparency, force=force)
    if as_json:
        click.echo(json.dumps(data, indent=2))
        return
    click.echo(text)
    for f in (out, plot_path, bode_path):
        if f is not None:
            click.echo(f"wrote {f}")
