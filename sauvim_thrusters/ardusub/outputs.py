"""The outputs' SERVOn_FUNCTION: read and saved, set to RC passthrough, restored; confirmed.

ArduSub drives output n with the function in SERVOn_FUNCTION: 33..40 are motors 1..8 (the
defaults of outputs 1..8 on a BlueROV2 Heavy), 51..66 are RCIN1..RCIN16, the passthrough of
RC input n, which follows RC_CHANNELS_OVERRIDE. Each PARAM_SET and PARAM_REQUEST_READ is
confirmed by a PARAM_VALUE and sent again until it is. What was saved is also kept in a
params file (``NAME,VALUE`` lines, which MAVProxy's ``param load``, Mission Planner and
QGroundControl read) until it is restored, so that a bridge that could not restore it, or
was killed, leaves it where the user can apply it, and its next start restores it.
No rclpy import.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

RCIN_BASE = 50  # RCINn = 50 + n
MOTOR_BASE = 32  # Motor m = 32 + m
DISABLED = 0

READ, SET = 'read', 'set'


def param_name(channel: int) -> str:
    return f'SERVO{channel}_FUNCTION'


def passthrough(channel: int) -> int:
    return RCIN_BASE + channel


def channel_of(name: str) -> int | None:
    """The output of a ``SERVOn_FUNCTION`` name, else None."""
    if name.startswith('SERVO') and name.endswith('_FUNCTION'):
        digits = name[5:-9]
        if digits.isdigit() and 1 <= int(digits) <= 16:
            return int(digits)
    return None


def default_function(channel: int) -> int:
    """ArduSub's default function of an output on an 8-motor frame."""
    return MOTOR_BASE + channel if channel <= 8 else DISABLED


@dataclass
class _Output:
    channel: int
    saved: int | None = None
    current: int | None = None  # the last PARAM_VALUE
    wanted: int | None = None  # None: only read
    sent_at: float = -1e9


class OutputFunctions:
    """The bookkeeping of the outputs' functions (sending is the caller's)."""

    def __init__(self, channels: Sequence[int], retry_after: float,
                 earlier: dict[int, int] | None = None):
        self.outputs = {c: _Output(c) for c in channels}
        self.retry_after = retry_after
        self.earlier = dict(earlier or {})  # saved by a previous run, not yet restored
        self.restoring = False
        self.notes: list[str] = []  # what the node should log, taken by the caller

    def recheck(self) -> None:
        """Read every output again (link back, autopilot rebooted): set what is not right."""
        for out in self.outputs.values():
            out.current = None
            out.sent_at = -1e9

    def on_param_value(self, name: str, value: float) -> bool:
        """A PARAM_VALUE; whether it was one of ours."""
        channel = channel_of(name)
        out = self.outputs.get(channel) if channel is not None else None
        if out is None or not math.isfinite(value):  # not ours, or no function at all
            return False
        function = int(round(value))
        out.current = function
        out.sent_at = -1e9  # answered: the next request may go at once
        if out.saved is None:
            out.saved = function
            if function == passthrough(out.channel):
                out.saved = self.earlier.get(out.channel, default_function(out.channel))
                self.notes.append(
                    f'{param_name(out.channel)} is already RCIN{out.channel} passthrough '
                    f'(a bridge that did not restore it); it will be restored to {out.saved} '
                    + ('(saved by that bridge)' if out.channel in self.earlier
                       else "(ArduSub's default)"))
        if not self.restoring:
            out.wanted = passthrough(out.channel)
        return True

    def begin_restore(self) -> None:
        self.restoring = True
        for out in self.outputs.values():
            out.wanted = out.saved
            out.sent_at = -1e9

    def due(self, now: float) -> list[tuple[str, int, int | None]]:
        """Requests to send now: (READ, channel, None) or (SET, channel, function)."""
        requests = []
        for out in self.outputs.values():
            if now - out.sent_at < self.retry_after:
                continue
            if self.restoring and out.saved is None:
                continue  # never read: nothing to restore
            if out.current is None:
                requests.append((READ, out.channel, None))
            elif out.wanted is not None and out.current != out.wanted:
                requests.append((SET, out.channel, out.wanted))
            else:
                continue
            out.sent_at = now
        return requests

    @property
    def configured(self) -> bool:
        """Every output confirmed on its passthrough."""
        return all(o.current == passthrough(o.channel) for o in self.outputs.values())

    @property
    def restored(self) -> bool:
        """Every saved function confirmed back."""
        return all(o.saved is None or o.current == o.saved for o in self.outputs.values())

    @property
    def saved(self) -> dict[int, int]:
        return {c: o.saved for c, o in self.outputs.items() if o.saved is not None}

    def unrestored(self) -> dict[int, int]:
        return {c: o.saved for c, o in self.outputs.items()
                if o.saved is not None and o.current != o.saved}


def functions_file(folder: Path, system_id: int) -> Path:
    return Path(folder) / f'ardusub_sys{system_id}_servo_functions.parm'


def write_functions(path: Path, functions: dict[int, int], header: str) -> None:
    """The functions as a params file (atomically: a half-written file is never left)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f'# {line}' for line in header.splitlines()]
    lines += [f'{param_name(c)},{f}' for c, f in sorted(functions.items())]
    tmp = path.with_suffix('.tmp')
    tmp.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    os.replace(tmp, path)


def read_functions(path: Path) -> dict[int, int]:
    """The functions of a params file written by write_functions ({} if none or unreadable)."""
    try:
        text = Path(path).read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError):
        return {}
    out = {}
    for line in text.splitlines():
        line = line.split('#')[0].replace(',', ' ').split()
        if len(line) == 2 and channel_of(line[0]) is not None:
            try:
                out[channel_of(line[0])] = int(float(line[1]))
            except ValueError:
                continue
    return out
