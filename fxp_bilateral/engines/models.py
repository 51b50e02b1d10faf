"""The controller implementations the engines run: the float reference and fixed-point
designs, each with the tables the kernels read."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from ..fixedpoint.design import Design
from ..model.graph import Graph
from ..netlist.lowering import lower
from ..netlist.netlist import Netlist
from .program import Lowered, const_row, float_rom_row, lower_programs


class Arithmetic(StrEnum):
    """How a controller computes: float64 (the reference) or bit-accurate fixed point."""

    FLOAT = "float"
    FIXED = "fixed"


@dataclass(frozen=True)
class FloatController:
    """The float64 reference: exact constants, float DAC model (round half up); ``axis``:
    which axis's values its per-axis constants take."""

    graph: Graph
    axis: int = 0

    def at_axis(self, k: int) -> FloatController:
        """The same controller on axis ``k`` of the device (its per-axis constants' values
        there)."""
        return self if k == self.axis or not self.graph.per_axis else FloatController(
            self.graph, k)

    @property
    def arithmetic(self) -> Arithmetic:
        return Arithmetic.FLOAT

    @property
    def exact_int64(self) -> bool:
        return True

    def const_row(self) -> np.ndarray:
        a = self.axis
        return np.array([n.value if n.axis_values is None else n.axis_values[a]
                         for n in self.graph.consts], dtype=np.float64)

    def type_table(self) -> np.ndarray:
        """None to read: the float program has no per-instruction table."""
        return np.zeros((1, 1), dtype=np.int64)

    def rom_row(self) -> np.ndarray:
        return float_rom_row(self.graph)


@dataclass(frozen=True)
class FixedController:
    """A fixed-point design, bit-accurate: its netlist's constants and cell steps; ``axis``:
    which axis's raw integers its per-axis constants take (one netlist for every axis)."""

    design: Design
    netlist: Netlist
    axis: int = 0

    @classmethod
    def of(cls, design: Design, axis: int = 0) -> FixedController:
        return cls(design, lower(design), axis)

    def at_axis(self, k: int) -> FixedController:
        """The same design on axis ``k`` of the device."""
        return self if k == self.axis or not self.netlist.per_axis else FixedController(
            self.design, self.netlist, k)

    @property
    def graph(self) -> Graph:
        return self.design.graph

    @property
    def arithmetic(self) -> Arithmetic:
        return Arithmetic.FIXED

    @property
    def exact_int64(self) -> bool:
        return self.netlist.fits_int64

    @property
    def lowered(self) -> Lowered:
        """The netlist's cell programs as the engines' instructions (engines/program.py,
        lowered once per netlist)."""
        return lower_programs(self.netlist, self.graph)

    def const_row(self) -> np.ndarray:
        return const_row(self.netlist, self.axis)

    def type_table(self) -> np.ndarray:
        return self.lowered.table

    def rom_row(self) -> np.ndarray:
        rom = self.lowered.rom or (0,)
        return np.array(rom, dtype=np.int64 if self.netlist.fits_int64 else object)


#: what the kernels run: per model its graph, arithmetic, whether every intermediate fits the
#: int64 kernels, the constants (graph order), the per-cell table and the tables' entries
#: (program.py)
Model = FloatController | FixedController


def as_model(m: Model | Design) -> Model:
    """A controller model; a design stands for its bit-accurate model."""
    return FixedController.of(m) if isinstance(m, Design) else m
