"""Placeholder, replaced by the fixed-point design module."""

from __future__ import annotations

from typing import Any


def default_types_table() -> dict[str, Any]:
    return {}
