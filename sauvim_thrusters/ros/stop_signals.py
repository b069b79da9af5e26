"""SIGINT and SIGTERM as a stop request, never an exception.

A terminal's Ctrl-C sends SIGINT to the whole process group and ``ros2 launch`` then sends
each node SIGINT again, so a node sees two or more signals, at any moment: during its
imports, while it builds its nodes, while spinning, inside ``destroy_node``. Python's default
SIGINT handler raises KeyboardInterrupt wherever the interpreter is (a traceback and exit
code -2 under launch), and rclpy's own handler shuts the context down at once (a node can
no longer publish its last, safe state). Here both signals only record the request:
``install()`` runs first thing in every executable; the C-level wake-up fd of ``signal``
reaches a thread at once, which sets the stop future the executor waits on.
No rclpy import: it must be installed before anything heavy is imported.
"""

from __future__ import annotations

import signal
import socket
import threading
from typing import Callable

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """Whether a stop was asked for; callbacks run (on a helper thread) at the first."""

    def __init__(self):
        self._event = threading.Event()
        self._lock = threading.Lock()
        self._callbacks: list[Callable[[], None]] = []
        self.signals: list[int] = []

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def request(self, signum: int | None = None) -> None:
        with self._lock:
            if signum is not None:
                self.signals.append(signum)
            first = not self._event.is_set()
            self._event.set()
            callbacks = list(self._callbacks) if first else []
        for callback in callbacks:
            callback()

    def on_request(self, callback: Callable[[], None]) -> None:
        """Call ``callback`` at the first request (at once if one was already made)."""
        with self._lock:
            if not self._event.is_set():
                self._callbacks.append(callback)
                return
        callback()

    def wait(self, timeout: float | None = None) -> bool:
        return self._event.wait(timeout)


STOP = StopRequest()
_installed = False


def _record(signum, frame) -> None:  # the Python-level handler: nothing that can raise
    pass


def _watch(sock: socket.socket) -> None:
    while True:
        try:
            data = sock.recv(64)
        except OSError:
            return
        if not data:
            return
        for signum in data:
            STOP.request(signum)


def install() -> None:
    """Make SIGINT/SIGTERM a stop request for this process (main thread; idempotent)."""
    global _installed
    if _installed:
        return
    reader, writer = socket.socketpair()
    writer.setblocking(False)
    for sig in SIGNALS:
        signal.signal(sig, _record)
    signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
    threading.Thread(target=_watch, args=(reader,), name='stop_signals', daemon=True).start()
    _installed = True
    _keep_open.append(writer)  # for the life of the process
    # The executables (bin/) block both signals first thing; a pending one arrives now.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


_keep_open: list[socket.socket] = []


def ignore() -> None:
    """Ignore SIGINT/SIGTERM from now on: the process is exiting, and Python's finalisation
    would restore the default handlers (a signal then kills the process: exit code -2)."""
    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
