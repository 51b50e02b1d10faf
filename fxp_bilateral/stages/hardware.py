"""The hardware report (Yosys on the generated Verilog, against the Virtex-5 LX30) as data."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..fileio import check_png, write_with
from ..pipeline import Pipeline
from ..targets.hw_report import (
    HwReport,
    Yosys,
    format_trade_off,
    plot_trade_off,
    require_yosys,
)

Log = Callable[[str], None]

__all__ = ["HwReport", "TradeOff", "hw_report", "trade_off"]


def hw_report(pipe: Pipeline, yosys: Yosys | None = None, log: Log = lambda s: None
              ) -> HwReport:
    """Yosys ``synth_xilinx -family xc5v`` on the design's Verilog (the datapath of the
    config's ``[hardware] dsp``): cells, logic depth, latency and rates."""
    from ..targets.hw_report import hw_report as run

    y = yosys or require_yosys()
    return run(pipe.netlist, pipe.target_options, y, log=log)


@dataclass(frozen=True)
class TradeOff:
    """The hardware report of the shared datapath with 1, 2, 4, 8 units, then the parallel
    one."""

    reports: tuple[HwReport, ...]

    def to_json(self) -> dict[str, Any]:
        return {"trade_off": [r.to_json() for r in self.reports]}

    def table(self) -> str:
        return format_trade_off(list(self.reports))

    def plot(self, path: Path, force: bool = False) -> None:
        check_png(path)
        write_with(Path(path), lambda p: plot_trade_off(list(self.reports), p), force=force)


def trade_off(pipe: Pipeline, yosys: Yosys | None = None, log: Log = lambda s: None
              ) -> TradeOff:
    from ..targets.hw_report import trade_off as run

    y = yosys or require_yosys()
    return TradeOff(tuple(run(pipe.netlist, pipe.target_options, y, log=log)))
