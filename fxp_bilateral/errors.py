"""The exception types the CLI turns into a one-line message."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user: config key, CLI argument, file or missing tool.

    The message is one line naming the key/file and the fix; the CLI prints it as
    ``error: <message>`` and exits with status 2, without a traceback.
    """


class ToolFailure(Exception):
    """An external tool failed on code this tool generated (a compiler, a simulator's build,
    Yosys, nextpnr): a failure of fxp-bilateral, not of the user's input.

    The message is one line: the target, the tool and its first error line. The CLI prints
    it as ``error: <message>`` and exits with status 1 (as a target failing its vectors);
    ``verify`` reports a testbench that failed to build as a failing row instead.
    """
