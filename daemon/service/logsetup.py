"""Log lines on stderr: plain for journald, with a time on a terminal.

Under systemd (JOURNAL_STREAM set, stderr not a TTY) each line starts with its
syslog priority, `<4>` for a warning, which journald turns into the entry's
priority; journald adds the time itself.
"""

from __future__ import annotations

import logging
import os
import sys

_PRIORITY = {logging.DEBUG: 7, logging.INFO: 6, logging.WARNING: 4, logging.ERROR: 3,
             logging.CRITICAL: 2}


class JournalFormatter(logging.Formatter):
    def format(self, record):
        priority = _PRIORITY.get(record.levelno, 6)
        return f"<{priority}>{record.name}: {super().format(record)}"


def setup_logging(level: int, stream=None, environ=os.environ) -> logging.Handler:
    """Route the `uav_stca` loggers (and warnings of libraries) to stream."""
    stream = stream or sys.stderr
    handler = logging.StreamHandler(stream)
    if environ.get("JOURNAL_STREAM") and not _isatty(stream):
        handler.setFormatter(JournalFormatter("%(message)s"))
    elif _isatty(stream):
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s",
                                               datefmt="%H:%M:%S"))
    else:
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level)
    return handler


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
