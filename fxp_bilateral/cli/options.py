"""Options shared by several commands."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from ..config import Config
from ..load import load_config
from ..pipeline import Pipeline
from ..tolerance import Tolerance, parse_tolerance

F = TypeVar("F", bound=Callable[..., Any])


_CONTROLLER_KEY = "fxpb_controller"


def _store_controller(ctx: click.Context, _param: click.Parameter, value: str | None) -> None:
    if value is not None:
        ctx.meta[_CONTROLLER_KEY] = value


def controller_option(f: F) -> F:
    """--controller NAME: a built-in controller or a user's module (read by get_config)."""
    return click.option(
        "--controller", metavar="NAME", default=None, expose_value=False, is_eager=True,
        callback=_store_controller,
        help="Controller: smc (the paper's sliding-mode controller, the default), 4ch (its "
             "practical 4-channel architecture), smc_fc (smc with friction compensation and a "
             "contact schedule) or path/to/module.py:build (your own; overrides [controller] "
             "name).")(f)


def selected_controller() -> str | None:
    ctx = click.get_current_context(silent=True)
    return None if ctx is None else ctx.meta.get(_CONTROLLER_KEY)


def config_option(f: F) -> F:
    """--config FILE and --controller NAME."""
    f = controller_option(f)
    return click.option(
        "--config", "config_path", type=click.Path(dir_okay=False, path_type=Path),
        default=None, help="TOML config overriding the built-in default (the paper's).")(f)


def force_option(f: F) -> F:
    return click.option("--force", is_flag=True, help="Overwrite existing output files.")(f)


def get_config(path: Path | None) -> Config:
    return load_config(path, controller=selected_controller())


def get_pipeline(path: Path | None, dsp: int | None = None) -> Pipeline:
    """The pipeline of the config at ``path`` (None: the built-in default) with the
    ``--controller`` chosen; ``dsp`` overrides its ``[hardware] dsp`` (the HDL datapath's
    multiplier units)."""
    from .. import api

    return api.load(path, controller=selected_controller(), dsp=dsp)


def echo_err(msg: str) -> None:
    """A progress line, a note or a warning: on stderr (stdout holds the result)."""
    click.echo(msg, err=True)


def dsp_option(f: F) -> F:
    return click.option(
        "--dsp", "dsp", type=click.IntRange(0, 1024), default=None, metavar="N",
        help="HDL datapath with N shared multiplier units (0: fully parallel; default: "
             "the config's [hardware] dsp).")(f)


def get_tolerance(pipe: Pipeline, spec: str | None) -> Tolerance:
    """``--tolerance`` over the config's ``[tolerance]`` (the config's alone without one)."""
    base = pipe.cfg.params.tolerance
    return parse_tolerance(spec, base) if spec else base


def tolerance_option(f: F) -> F:
    return click.option(
        "--tolerance", "tolerance", default=None, metavar="adc=N,dac=N,overflow=N",
        help="Tolerance against the float reference (default: the config's [tolerance], "
             "adc=2,dac=8,overflow=0).")(f)


def selection_options(f: F) -> F:
    """--group / --node / --scenario: which nodes vary and which scenarios judge them."""
    f = click.option("--scenario", default="all", show_default=True,
                     help="Scenario name, or 'all'.")(f)
    f = click.option("--node", "nodes", multiple=True, metavar="NAME",
                     help="Vary this data node (repeatable; default: every data node).")(f)
    return click.option("--group", "groups", multiple=True, metavar="NAME",
                        help="Vary the data nodes of this group (repeatable).")(f)


def scale_options(f: F) -> F:
    """--jobs / --scheduler: where the batches run."""
    f = click.option("--scheduler", default=None, metavar="ADDRESS",
                     help="Run the batches on this Dask scheduler (tcp://host:8786; needs "
                          "the 'dask' extra). Results are identical to a local run.")(f)
    return click.option("--jobs", type=click.IntRange(1, 256), default=1, show_default=True,
                        help="Local worker processes (each runs its batch on one core).")(f)


class ProgressBar:
    """A tqdm bar on stderr when stdout is a terminal, silent otherwise; call with the number
    of runs just finished."""

    def __init__(self, desc: str, total: int | None = None, enabled: bool = True) -> None:
        import sys

        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr, leave=False,
                        disable=not (enabled and sys.stdout.isatty()), dynamic_ncols=True)

    def __call__(self, n: int) -> None:
        self.bar.update(n)

    def close(self) -> None:
        self.bar.close()


def program() -> str:
    """The command as the user can type it again: ``fxp-bilateral`` when that is on PATH
    (an activated venv, a global install), else the path it was run by
    (``.venv/bin/fxp-bilateral``)."""
    import shutil
    import sys

    given = sys.argv[0] if sys.argv and sys.argv[0] else "fxp-bilateral"
    found = shutil.which("fxp-bilateral")
    if Path(given).name != "fxp-bilateral" or (
            found is not None and Path(found).resolve() == Path(given).resolve()):
        return "fxp-bilateral"
    return given
