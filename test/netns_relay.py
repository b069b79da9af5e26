"""The user-space wire of a ``netns.HostPair`` where the kernel has no ``tc netem``.

Run as ``python netns_relay.py TAP_A TAP_B LOSS DELAY``: it forwards Ethernet frames
between two TAP devices, one in each namespace, dropping and delaying them as netem would.
"""

from __future__ import annotations

import json
import os
import random
import select
import sys
import time
from collections import deque


def _open_tap(name: str) -> int:
    import fcntl
    import struct
    tunsetiff, iff_tap, iff_no_pi = 0x400454ca, 0x0002, 0x1000
    fd = os.open('/dev/net/tun', os.O_RDWR)
    fcntl.ioctl(fd, tunsetiff, struct.pack('16sH', name.encode(), iff_tap | iff_no_pi))
    return fd


def _relay(tap_a: str, tap_b: str, loss: float, delay: float) -> None:
    """Forward Ethernet frames between two TAP devices, dropping ``loss`` of them and
    delaying the rest by ``delay`` seconds, independently in each direction (as netem
    on both ends). Stops when stdin closes; ``counts`` on stdin prints the counts."""
    fds = {'a': _open_tap(tap_a), 'b': _open_tap(tap_b)}
    other = {'a': 'b', 'b': 'a'}
    queues = {'a': deque(), 'b': deque()}  # frames (due time, bytes) to write to that side
    counts = {f'{s}->{other[s]}': {'forwarded': 0, 'dropped': 0} for s in 'ab'}
    rng = random.Random(0)
    print('ready', flush=True)
    readers = {fds['a']: 'a', fds['b']: 'b', sys.stdin.fileno(): 'control'}
    while True:
        now = time.monotonic()
        for side, queue in queues.items():
            while queue and queue[0][0] <= now:
                try:
                    os.write(fds[side], queue.popleft()[1])
                except OSError:  # that side's link is down: the frame is lost
                    pass
        due = [q[0][0] for q in queues.values() if q]
        timeout = max(0.0, min(due) - now) if due else 0.5
        ready, _, _ = select.select(list(readers), [], [], timeout)
        for fd in ready:
            side = readers[fd]
            if side == 'control':
                line = sys.stdin.readline()
                if not line:
                    return
                print(json.dumps(counts), flush=True)
                continue
            try:
                frame = os.read(fd, 65536)
            except OSError:
                continue
            direction = counts[f'{side}->{other[side]}']
            if rng.random() < loss:
                direction['dropped'] += 1
            else:
                direction['forwarded'] += 1
                queues[other[side]].append((time.monotonic() + delay, frame))


if __name__ == '__main__':
    _relay(sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))
