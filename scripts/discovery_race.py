#!/usr/bin/env python3
"""Per start in a packet capture of ``bench_startup.py``: whether the running participant's
answer to the newcomer's first announcement came in time (docs/runtime.md, start-up).

For each participant that joins after the measuring process (the domain's first
participant, 0; the started executable is participant 1): when its first announcement
(DATA(p) to the multicast group) went out on its first and its second interface, when the
running participant's unicast DATA(p) to it left, and when the newcomer first sent
anything to the running participant's unicast port, i.e. when it knew of it. Fast DDS 2.14
registers a participant's receivers only after it has sent its first announcement on every
interface, so an answer sent before the second of those sends is dropped. UDP only: give
the executables a UDP-only profile (``--node-profile``) to see every packet.

    tcpdump -i any -w /tmp/d.pcap udp portrange 41650-41899 &   # domain 137, as root
    python scripts/bench_startup.py --nodes naive_allocator --domain 137 --settle 0.3 \\
        --node-profile UDP_ONLY.xml --each
    kill %1; python scripts/discovery_race.py /tmp/d.pcap --domain 137

Needs tshark (Debian package tshark) for the RTPS dissector.
"""

from __future__ import annotations

import argparse
import subprocess
import sys


def packets(pcap: str) -> list[tuple[float, int, str, str, str]]:
    fields = ['frame.time_relative', 'udp.dstport', 'ip.dst', 'rtps.guidPrefix.src',
              '_ws.col.Info']
    out = subprocess.run(['tshark', '-r', pcap, '-T', 'fields']
                         + [arg for f in fields for arg in ('-e', f)],
                         capture_output=True, text=True, check=True).stdout
    rows = []
    for line in out.splitlines():
        time, port, dst, prefix, info = line.split('\t')
        if prefix and port:
            rows.append((float(time), int(port), dst, prefix, info))
    return rows


def announcement(row) -> bool:
    return row[2].startswith('239.') and 'DATA(p)' in row[4] and '[UD]' not in row[4]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('pcap')
    parser.add_argument('--domain', type=int, required=True)
    args = parser.parse_args(argv)
    base = 7400 + 250 * args.domain
    running_port, newcomer_port = base + 10, base + 12  # participants 0 and 1 (RTPS 9.6.1.1)
    rows = packets(args.pcap)
    first_seen: dict[str, float] = {}
    for row in rows:
        if announcement(row):
            first_seen.setdefault(row[3], row[0])
    # the running participant answers on the newcomer's port; one per run, or one per start
    # with bench_startup's --fresh-peer
    running = {r[3] for r in rows if r[1] == newcomer_port}
    newcomers = [p for p in first_seen if p not in running]
    if not running or not newcomers:
        print('no start in the capture')
        return 1
    print('newcomer\'s first announcement on its 2nd interface, after its 1st (us); the '
          'answer to it (us); the newcomer knows the running participant (ms); in time')
    lost = 0
    for newcomer in newcomers:
        t0 = first_seen[newcomer]
        peer = max((p for p in running if first_seen.get(p, -1.0) <= t0),
                   key=lambda p: first_seen[p])
        sends = [r[0] for r in rows if r[3] == newcomer and announcement(r)]
        answer = next((r[0] for r in rows if r[3] == peer and r[1] == newcomer_port
                       and 'DATA(p)' in r[4] and r[0] >= t0), None)
        known = next((r[0] for r in rows if r[3] == newcomer and r[1] == running_port), None)
        second = sends[1] - t0 if len(sends) > 1 else None
        in_time = answer is not None and second is not None and answer - t0 > second
        lost += not in_time
        print(f'{second * 1e6 if second is not None else float("nan"):6.0f}; '
              f'{(answer - t0) * 1e6 if answer is not None else float("nan"):6.0f}; '
              f'{(known - t0) * 1e3 if known is not None else float("nan"):8.1f}; '
              f'{"yes" if in_time else "no"}')
    print(f'{lost} of {len(newcomers)} answers sent before the newcomer had finished its '
          'first announcement')
    return 0


if __name__ == '__main__':
    sys.exit(main())
