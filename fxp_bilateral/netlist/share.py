"""The resource-shared HDL datapath: the binding with the fewest DSP48E whose latency fits the
control period (:func:`shared_schedule` refuses with the smallest unit count that fits)."""

from __future__ import annotations

from ..errors import UserError
from .dsp import dsp48e_count
from .ir import products
from .netlist import Netlist
from .schedule import list_schedule, operand_widths
from .timing import MAX_LEVELS, Schedule


def best_schedule(nl: Netlist, n_units: int, max_levels: int = MAX_LEVELS,
                  period_cycles: int | None = None,
                  shift_adds: frozenset[str] = frozenset()) -> Schedule:
    """Of the bindings tried on ``n_units`` units (any unit takes any product; or k of the
    units take the products wider than one DSP48E), the one with the fewest DSP48E among
    those whose latency fits the period, then the shortest latency, then the fewest register
    bits: the units exist to save DSP48E, and the period has room. (A unit the schedule
    never needs is left out; shift-adds take none.)"""
    tries = [list_schedule(nl, n_units, max_levels, shift_adds=shift_adds)]
    if any(c.name not in shift_adds and dsp48e_count(*operand_widths(c)[:2]) > 1
           for c in products(nl)):
        tries += [list_schedule(nl, n_units, max_levels, k, shift_adds)
                  for k in range(1, n_units)]
    fits = [s for s in tries if period_cycles is None or s.latency <= period_cycles] or tries
    return min(fits, key=lambda s: (s.dsp48e or 0, s.latency, sum(s.register_widths)))


def shared_schedule(nl: Netlist, n_units: int, max_levels: int = MAX_LEVELS,
                    period_cycles: int | None = None,
                    shift_adds: frozenset[str] = frozenset()) -> Schedule:
    """The shared datapath's schedule; with ``period_cycles``, a UserError naming the
    smallest unit count whose latency fits the period when ``n_units`` does not."""
    s = best_schedule(nl, n_units, max_levels, period_cycles, shift_adds)
    if period_cycles is not None and s.latency > period_cycles:
        n_products = len(products(nl))
        for n in range(n_units + 1, max(n_products, n_units) + 1):
            if best_schedule(nl, n, max_levels, period_cycles,
                             shift_adds).latency <= period_cycles:
                raise UserError(
                    f"dsp = {n_units}: the shared datapath's latency {s.latency} cycles "
                    f"exceeds the control period ({period_cycles} cycles); the smallest "
                    f"number of multiplier units that fits is {n} (set [hardware] dsp = {n})")
        par = list_schedule(nl, None, max_levels, shift_adds=shift_adds)
        raise UserError(
            f"dsp = {n_units}: latency {s.latency} cycles exceeds the control period "
            f"({period_cycles} cycles) with any number of units (parallel: {par.latency}); "
            "raise [hardware] clock_hz or the control period, or lower max_levels' "
            "chaining")
    return s
