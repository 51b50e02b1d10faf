"""The hardware evidence as data: the Yosys report on the generated Verilog (against the
Virtex-5 LX30, or a Kintex-7), the trade-off of the shared datapath, and place and route
with timing on a Lattice ECP5 (nextpnr)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ToolFailure, UserError
from ..fileio import check_png, write_with
from ..pipeline import Pipeline
from ..targets.hw_report import HwReport, format_axes_trade_off, format_trade_off, plot_trade_off
from ..targets.pnr import Nextpnr, PnrReport, find_nextpnr, summary_line
from ..targets.pnr import place_and_route as run_pnr
from ..targets.yosys import ECP5_ORDER, XILINX_ORDER, Yosys, find_yosys, require_yosys

Log = Callable[[str], None]

__all__ = ["AxesTradeOff", "HwReport", "PnrReport", "TradeOff", "axes_trade_off", "hw_report",
           "place_and_route", "pnr_stage", "trade_off"]


def hw_report(pipe: Pipeline, yosys: Yosys | None = None, log: Log = lambda s: None,
              family: str = "xc5v") -> HwReport:
    """Yosys ``synth_xilinx -family xc5v`` (or ``xc7``) on the design's Verilog (the datapath
    of the config's ``[hardware] dsp``): cells, logic depth, latency and rates."""
    from ..targets.hw_report import hw_report as run

    y = yosys or require_yosys(order=XILINX_ORDER)
    return run(pipe.netlist, pipe.target_options, y, log=log, family=family)


def place_and_route(pipe: Pipeline, device: str | None = None, seed: int = 1,
                    yosys: Yosys | None = None, nextpnr: Nextpnr | None = None,
                    log: Log = lambda s: None) -> PnrReport:
    """``synth_ecp5`` and nextpnr-ecp5 on the design's Verilog: the routed Fmax, the slack at
    ``[hardware] clock_hz``, the utilisation and the critical path by node name, on
    ``device`` (default: the smallest LFE5U that holds it) with placement seed ``seed``."""
    from ..targets.pnr import place_and_route as run

    y = yosys or require_yosys(order=ECP5_ORDER)
    return run(pipe.netlist, pipe.target_options, device, seed, y, nextpnr, log)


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


def trade_off(pipe: Pipeline, yosys: Yosys | None = None, log: Log = lambda s: None,
              family: str = "xc5v") -> TradeOff:
    """The shared datapath with 1, 2, 4 and 8 multiplier units and the parallel one, each
    through :func:`hw_report`."""
    from ..targets.hw_report import trade_off as run

    y = yosys or require_yosys(order=XILINX_ORDER)
    return TradeOff(tuple(run(pipe.netlist, pipe.target_options, y, log=log, family=family)))


@dataclass(frozen=True)
class AxesTradeOff:
    """The datapath serving 1, 2, 3, 6 and 12 axes, parallel and with one shared unit: a
    report each, or the refusal of a combination that exceeds the period."""

    reports: tuple[HwReport | str, ...]

    def to_json(self) -> dict[str, Any]:
        return {"axes_trade_off": [r if isinstance(r, str) else r.to_json()
                                   for r in self.reports]}

    def table(self) -> str:
        return format_axes_trade_off(list(self.reports))

    def plot(self, path: Path, force: bool = False) -> None:
        """The figure (targets/hw_axes_plot.py): every axis's cycles and the cells per n."""
        from ..targets.hw_axes_plot import plot_axes_trade_off

        check_png(path)
        write_with(Path(path), lambda p: plot_axes_trade_off(list(self.reports), p),
                   force=force)


def axes_trade_off(pipe: Pipeline, yosys: Yosys | None = None, log: Log = lambda s: None,
                   family: str = "xc5v", axes: tuple[int, ...] | None = None) -> AxesTradeOff:
    """Latency L + (n−1)·II, DSP48, LUT, FF and RAM of the datapath serving each axis count
    (default 1, 2, 3, 6, 12), fully parallel and with one shared multiplier unit."""
    from ..targets.hw_report import AXES_TRADE_OFF
    from ..targets.hw_report import axes_trade_off as run

    y = yosys or require_yosys(order=XILINX_ORDER)
    return AxesTradeOff(tuple(run(pipe.netlist, pipe.target_options, y, axes or AXES_TRADE_OFF,
                                  log=log, family=family)))


def pnr_stage(pipe: Pipeline, out: Path, log: Log) -> PnrReport | None:
    """The main job's place and route, where nextpnr-ecp5 and a Yosys are found (and
    ``FXPB_NO_PNR`` is not set): ``hw_pnr.json`` and ``hw_pnr.txt`` in ``out`` (no run times:
    same config, same bytes), the figures under ``pnr`` in ``hw_report.json`` and the routed
    path in ``hw_report.txt``, where the report's delay model stood alone."""
    if os.environ.get("FXPB_NO_PNR"):
        log("  place and route: skipped (FXPB_NO_PNR is set)")
        return None
    np = find_nextpnr()
    y = find_yosys(order=ECP5_ORDER)
    if np is None or y is None:
        log("  place and route: skipped (nextpnr-ecp5 not found: pip install "
            "'fxp-bilateral[fpga]')")
        return None
    try:
        rep = run_pnr(pipe.netlist, pipe.target_options, None, 1, y, np, log)
    except (UserError, ToolFailure) as e:  # the main job's other outputs stand
        log(f"  place and route: not made: {e}")
        return None
    d = rep.to_json(timing=False)
    (out / "hw_pnr.json").write_text(json.dumps(d, indent=2) + "\n")
    (out / "hw_pnr.txt").write_text(rep.format(timing=False) + "\n")
    hw = out / "hw_report.json"
    if hw.is_file():
        data = json.loads(hw.read_text())
        data["pnr"] = d
        hw.write_text(json.dumps(data, indent=2) + "\n")
        txt = out / "hw_report.txt"
        txt.write_text(txt.read_text() + f"routed instead of the delay model: {summary_line(d)} "
                       f"({rep.critical_path_ns:.2f} ns; hw_pnr.txt)\n")
    log(f"  {summary_line(d)}")
    return rep
