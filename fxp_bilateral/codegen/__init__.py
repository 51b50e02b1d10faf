"""Code generators: one small class per target language (C, HLS C++; HDL later).

Each generator reads the one :class:`~fxp_bilateral.design.Design` (graph + types), computes
every width, literal and shift in Python, and hands finished strings to a Jinja2 template in
``templates/`` that only lays the code out (STYLE.md, "Templates").
"""

from __future__ import annotations

from .base import TARGETS, GeneratedFile, Generator, generator_for

__all__ = ["GeneratedFile", "Generator", "generator_for", "TARGETS"]
