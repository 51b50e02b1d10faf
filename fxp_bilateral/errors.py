"""The one exception type the CLI turns into a one-line message."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user: config key, CLI argument, file or missing tool.

    The message is one line naming the key/file and the fix; the CLI prints it as
    ``error: <message>`` and exits with status 2, without a traceback.
    """
