"""What the nodes count and report about their inputs: rejected messages by topic and
reason, stale commands, and the DiagnosticStatus they publish."""

from __future__ import annotations

import time
from collections import Counter

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

DIAGNOSTICS_PERIOD = 1.0  # s, as diagnostic_updater's default


class RejectCounter:
    """Counts rejected inputs by topic and reason; logs each reason throttled."""

    def __init__(self, logger, throttle: float = 2.0):
        self._logger = logger
        self._throttle = throttle
        self.counts: Counter = Counter()

    def reject(self, topic: str, reason: str) -> None:
        self.counts[topic] += 1
        self._logger.warning(f'rejected {topic}: {reason} ({self.counts[topic]} so far)',
                             throttle_duration_sec=self._throttle)

    @property
    def total(self) -> int:
        return sum(self.counts.values())


def waited_longer_than(info: dict, seconds: float) -> bool:
    """Whether a message has waited longer than ``seconds`` since the middleware received it
    (``received_timestamp``: this host's system clock; absent or 0 if the rmw has none)."""
    received = info.get('received_timestamp', 0)
    return received > 0 and time.time_ns() - received > seconds * 1e9


class StaleCommands:
    """Skips the commands of one topic that waited longer than ``command_max_age``; counts
    them and logs (throttled)."""

    def __init__(self, logger, topic: str, throttle: float = 2.0):
        self._logger = logger
        self._topic = topic
        self._throttle = throttle
        self.count = 0

    def skip(self, info: dict, max_age: float) -> bool:
        if not waited_longer_than(info, max_age):
            return False
        self.count += 1
        self._logger.warning(f'skipped a stale {self._topic} command: it waited over '
                             f'{max_age * 1e3:g} ms after arriving ({self.count} so far)',
                             throttle_duration_sec=self._throttle)
        return True


def status(node_name: str, hardware_id: str, task: str, level: bytes, message: str,
           values: dict) -> DiagnosticStatus:
    """One status named '<node>: <task>', its values as strings."""
    return DiagnosticStatus(
        level=level, name=f'{node_name}: {task}', message=message, hardware_id=hardware_id,
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
