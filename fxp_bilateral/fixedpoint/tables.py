"""``[types]`` tables as data: the committed default design and design rules, and the merge
of a user's table over a controller's (the design, :mod:`.design`, parses and resolves
them). The controllers declare their rules with these, without the design's machinery."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

DEFAULT_TYPES_FILE = Path(__file__).resolve().parents[1] / "data" / "default_design.toml"
DEFAULT_SEED_FILE = Path(__file__).resolve().parents[1] / "data" / "default_design_seed.toml"

@cache
def _read_cached(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def default_types_table() -> dict[str, Any]:
    """The [types] table of the committed default design (derived by range analysis)."""
    return dict(tomllib.loads(_read_cached(DEFAULT_TYPES_FILE)).get("types", {}))


def default_rules_table() -> dict[str, Any]:
    """The default design rules (word lengths and modes; IWLs derived from the ranges)."""
    return dict(tomllib.loads(_read_cached(DEFAULT_SEED_FILE)).get("types", {}))


def merge_types(base: Mapping[str, Any], user: Mapping[str, Any]) -> dict[str, Any]:
    """``user``'s [types] over ``base``'s, key by key: [types.default] keys, and per group or
    node an entry of its own (an inline table merges into the base's, a type string replaces
    it; a ``type`` drops the base's ``wl`` and a ``wl`` its ``type``)."""
    def first(user_part: dict[str, Any], base_part: dict[str, Any]) -> dict[str, Any]:
        # the user's keys in the user's order, then the base's other keys
        return {**user_part, **{k: v for k, v in base_part.items() if k not in user_part}}

    out: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for sub, val in user.items():
        if sub == "default" and isinstance(val, dict) and isinstance(out.get(sub), dict):
            out[sub] = first(val, out[sub])
        elif sub in ("groups", "nodes") and isinstance(val, dict) and \
                isinstance(out.get(sub), dict):
            merged: dict[str, Any] = {}
            for name, entry in val.items():
                old = out[sub].get(name)
                if isinstance(entry, dict) and isinstance(old, dict):
                    keep = {k: v for k, v in old.items() if not (
                        (k == "wl" and "type" in entry) or (k == "type" and "wl" in entry))}
                    merged[name] = first(entry, keep)
                else:
                    merged[name] = entry
            out[sub] = first(merged, out[sub])
        else:
            out[sub] = val  # anything else: validated (and refused) by parse_types_table
    return out
