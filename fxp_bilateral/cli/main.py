"""``fxp-bilateral``: the click command line, a thin layer over :mod:`fxp_bilateral.api`.

Every user error ends as one line on stderr (``error: …``), exit status 2, no traceback; a
tool that fails on generated code (:class:`~fxp_bilateral.errors.ToolFailure`) the same way
with exit status 1.
"""

from __future__ import annotations

import signal
import sys
from typing import Any

import click

from .. import __version__
from ..errors import ToolFailure, UserError


class _Failure(click.ClickException):
    """A ToolFailure on its way out: one line, exit status 1."""

    exit_code = 1


class FxpGroup(click.Group):
    """A group whose errors are one line: ``error: <message>`` and exit status 2 (bad input,
    a missing tool) or 1 (a tool failing on generated code)."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except UserError as e:
            raise click.ClickException(str(e)) from None
        except ToolFailure as e:
            raise _Failure(str(e)) from None
        except OSError as e:  # an output path that cannot be written, a full disk, ...
            where = f"{e.filename}: " if e.filename else ""
            raise click.ClickException(f"{where}{e.strerror or e}; check the path, its "
                                       "permissions and the free space") from None

    def main(self, *args: Any, **kwargs: Any) -> Any:  # type: ignore[override]
        standalone = kwargs.pop("standalone_mode", True)
        try:
            return super().main(*args, standalone_mode=False, **kwargs)  # type: ignore[call-overload]
        except click.exceptions.Exit as e:
            if standalone:
                sys.exit(e.exit_code)
            raise
        except click.Abort:
            click.echo("error: aborted", err=True)
            sys.exit(130)
        except click.ClickException as e:
            if not standalone:
                raise
            msg = e.format_message().replace("\n", " ")
            hint = ""
            if isinstance(e, click.UsageError) and e.ctx is not None:
                hint = f" (see '{e.ctx.command_path} --help')"
            click.echo(f"error: {msg}{hint}", err=True)
            sys.exit(1 if isinstance(e, _Failure) else 2)


@click.group(cls=FxpGroup, context_settings={"help_option_names": ["-h", "--help"],
                                             "max_content_width": 100},
             epilog="Every metric, report column and file format is defined in "
                    "docs/reference.md (installed as fxp_bilateral/_docs/reference.md); the "
                    "Python API in docs/api.md (fxp_bilateral/_docs/api.md).")
@click.version_option(__version__, prog_name="fxp-bilateral")
def cli() -> None:
    """Bit-exact fixed-point FPGA flow for the robust bilateral controller.

    Simulates the paper's teleoperator in float (the reference), models the controller
    bit-accurately in fixed point (LabVIEW FPGA semantics), generates C, HLS C++, Verilog and
    VHDL with golden vectors and self-checking testbenches, proves them bit-exact with gcc,
    g++, Verilator, Icarus and GHDL, reports the design (ranges, types) and its Virtex-5
    cost (Yosys), and explores word lengths (sweep, optimize). Start with: fxp-bilateral flow
    """


# Every command, registered by its object: a missing module is an ImportError, never a
# silently missing command.
from . import (  # noqa: E402  (the commands import the group's helpers, not the group)
    analyze_cmd,
    compare_cmd,
    config_cmd,
    design_cmd,
    flow_cmd,
    generate_cmd,
    hw_report_cmd,
    optimize_cmd,
    quantize_cmd,
    ranges_cmd,
    regenerate_cmd,
    simulate_cmd,
    sweep_cmd,
    vectors_cmd,
    verify_cmd,
)

COMMANDS: tuple[click.Command, ...] = (
    flow_cmd.flow, simulate_cmd.simulate, design_cmd.design, ranges_cmd.ranges,
    quantize_cmd.quantize, vectors_cmd.vectors, generate_cmd.generate, verify_cmd.verify,
    hw_report_cmd.hw_report_cmd, sweep_cmd.sweep_cmd, optimize_cmd.optimize_cmd,
    analyze_cmd.analyze, compare_cmd.compare_cmd, config_cmd.config, regenerate_cmd.regenerate)
for _cmd in COMMANDS:
    cli.add_command(_cmd)


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM unwinds like Ctrl-C: temporary outputs are removed, finished ones kept."""
    raise KeyboardInterrupt


def main() -> None:
    signal.signal(signal.SIGTERM, _terminate)
    cli.main(prog_name="fxp-bilateral")
