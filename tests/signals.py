"""Signals in the tests' child processes."""

from __future__ import annotations

import signal


def interruptible() -> None:
    """Ctrl-C as a terminal gives it (a ``preexec_fn``): a suite started in the background (``cmd &``, as
    some CI runners do) has SIGINT ignored, and a child inherits that (Python then installs no handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
