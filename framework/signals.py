"""Stop signals of a run: the first ends it after the current step, a later one aborts at once.

``Simulation.run`` installs :func:`_stop_signals` for its duration; ``gsph run`` ignores
:data:`STOP_SIGNALS` outside it.
"""

from __future__ import annotations

import contextlib
import signal
import threading

#: signals that stop a run like Ctrl-C
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class _StopSignals:
    """The first stop signal ends the run after the current step; a later one ends the
    set-up or the step's computation at once, and is ignored anywhere else (records,
    writes, shutdown), so the output is always consistent."""

    def __init__(self):
        self.received = 0
        self._abortable = False

    def handler(self, signum, frame):
        if not self.received:
            self.received = signum
        elif self._abortable:
            self._abortable = False
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def abortable(self):
        self._abortable = True
        try:
            yield
        finally:
            self._abortable = False


@contextlib.contextmanager
def _stop_signals():
    """Handle :data:`STOP_SIGNALS` while the run lasts (in the main thread only)."""
    signals = _StopSignals()
    if threading.current_thread() is not threading.main_thread():
        yield signals
        return
    previous = {sig: signal.signal(sig, signals.handler) for sig in STOP_SIGNALS}
    try:
        yield signals
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
