"""Options shared by several commands."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from ..config import Config, load_config
from ..pipeline import Pipeline

F = TypeVar("F", bound=Callable[..., Any])


def config_option(f: F) -> F:
    return click.option(
        "--config", "config_path", type=click.Path(dir_okay=False, path_type=Path),
        default=None, help="TOML config overriding the built-in default (the paper's).")(f)


def force_option(f: F) -> F:
    return click.option("--force", is_flag=True, help="Overwrite existing output files.")(f)


def get_config(path: Path | None) -> Config:
    return load_config(path)


def get_pipeline(path: Path | None, dsp: int | None = None) -> Pipeline:
    """The pipeline of the config at ``path`` (None: the built-in default); ``dsp``
    overrides its ``[hardware] dsp`` (the HDL datapath's multiplier units)."""
    cfg = load_config(path)
    if dsp is not None:
        p = cfg.params
        cfg = dataclasses.replace(cfg, params=dataclasses.replace(
            p, hardware=dataclasses.replace(p.hardware, dsp=dsp)))
    return Pipeline(cfg)


def dsp_option(f: F) -> F:
    return click.option(
        "--dsp", "dsp", type=click.IntRange(0, 1024), default=None, metavar="N",
        help="HDL datapath with N shared multiplier units (0: fully parallel; default: "
             "the config's [hardware] dsp).")(f)
