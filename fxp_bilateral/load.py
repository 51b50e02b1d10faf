"""Loading a configuration, one pass down: read the file, parse it into ``Params``
(:mod:`fxp_bilateral.config`), build the controller's graph, resolve the ``[types]`` table
against that graph (:func:`load_run`; :class:`~fxp_bilateral.pipeline.Pipeline` takes the
graph it built). Each step is one function, called once per configuration.

The controller is loaded and its graph built (a malformed controller is refused here, before
any work); a config without ``[types]`` gets the controller's design rules (IWLs from the
config's own float ranges: a committed explicit design was derived for the default
parameters and need not fit others); a config with one gets it merged over those rules, key
by key; either is validated against the graph's node and group names.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from .config import Config, parse_config, read_config_file
from .controllers import build_graph, controller_info
from .errors import UserError
from .fixedpoint.design import parse_types_table
from .fixedpoint.tables import merge_types
from .model.graph import Graph
from .params import Params
from .targets.names import check_names

__all__ = ["load_config", "load_run", "builtin_config", "config_from_dict", "controller_graph",
           "resolve_types"]


def controller_graph(p: Params) -> Graph:
    """The controller's graph (:func:`~fxp_bilateral.controllers.build_graph`), refused
    when a node is one no target can spell (every target's reserved names: a bad name is
    refused here, by every command, not at code generation)."""
    g = build_graph(p)
    try:
        check_names(g)
    except UserError as e:
        raise UserError(f"controller '{p.controller.name}': {e}") from None
    return g


def resolve_types(cfg: Config, graph: Graph) -> Config:
    """``cfg`` with its effective ``[types]`` table (module doc), validated against
    ``graph``, its controller's graph."""
    name = cfg.params.controller.name
    rules = controller_info(name).rules
    if cfg.types:  # keys, names, type strings and modes: checked before any work starts
        types = merge_types(rules, cfg.types)
        parse_types_table(types, graph, cfg.source)
    else:
        types = rules
        parse_types_table(types, graph, f"controller '{name}' DESIGN_RULES")
    return dataclasses.replace(cfg, types=types)


def builtin_config(controller: str | None = None) -> Config:
    """The built-in default configuration of ``controller`` (default: the paper's): the
    paper's parameters and the controller's committed design, else its design rules. Not
    checked against the graph (:func:`load_run` does that)."""
    default = Params().controller.name
    if controller is None or controller == default:
        return Config(types=controller_info(default).default_types)
    cfg = parse_config({}, "--controller", controller)
    return dataclasses.replace(cfg, types=controller_info(controller).rules)


def load_run(path: str | Path | None, controller: str | None = None
             ) -> tuple[Config, Graph | None]:
    """The configuration at ``path`` (None: the built-in default) with ``controller``
    (``--controller``) over the file's choice, and its controller's graph on axis 0, each
    step once (module doc). The graph is None only for the built-in default, whose committed
    design needs no check."""
    if path is None:
        if controller is None or controller == Params().controller.name:
            return builtin_config(controller), None
        cfg = parse_config({}, "--controller", controller)
    else:
        data = read_config_file(path)
        table = data.get("controller")
        if isinstance(table, dict) and isinstance(table.get("name"), str):
            table["name"] = _beside(table["name"], Path(path).parent)
        cfg = parse_config(data, str(path), controller)
    graph = controller_graph(cfg.params)  # the controller loads and its graph is valid
    return resolve_types(cfg, graph), graph


def config_from_dict(data: dict[str, Any], src: str = "<dict>",
                     controller: str | None = None) -> Config:
    """A parsed TOML document validated, merged onto the defaults and resolved against its
    controller; ``controller`` (``--controller``) overrides its ``[controller] name``."""
    cfg = parse_config(data, src, controller)
    return resolve_types(cfg, controller_graph(cfg.params))


def load_config(path: str | Path | None, controller: str | None = None) -> Config:
    """The built-in default, or the default overridden by the TOML file at ``path``;
    ``controller`` selects the controller (``--controller``) over the file's choice."""
    return load_run(path, controller)[0]


def _beside(ref: str, folder: Path) -> str:
    """A controller module named in a config file is relative to the file's folder (given
    back as a path from the working folder); built-in names and absolute paths stay."""
    ref = ref.strip()
    path, sep, func = ref.partition(":") if not ref.endswith(".py") else (ref, "", "")
    if not path.endswith(".py") or Path(path).is_absolute():
        return ref
    return os.path.normpath(os.path.join(folder, path)) + sep + func

