#!/usr/bin/env python3
"""Per start in a packet capture of ``bench_startup.py``: whether the newcomer used the running
participant's answer to its first announcement (docs/runtime.md, start-up).

For each participant that joins after the measuring process (the domain's first
participant, 0; the started executable is participant 1): when its first announcement
(DATA(p) to the multicast group) went out on its first and its second interface, when the
running participant's answer (its DATA(p) to the newcomer's port) left, when the newcomer
first sent anything to the running participant's port (it knew of it then), and which
DATA(p) of the running participant that followed: the answer, or a later periodic
announcement because the answer was lost. Fast DDS 2.14 registers a participant's receivers
only after it has sent its first announcement on every interface, and drops what its
listening threads read before that; an answer that left before the second send was lost
when a listening thread read it at once, and kept when it read it later. UDP only: give the
executables a UDP-only profile (``--node-profile``) to see every packet.

    tcpdump -i any -w d.pcap udp portrange 41650-41899 &   # domain 137, as root
    python benchmarks/bench_startup.py --nodes naive_allocator --domain 137 --settle 0.3 \\
        --node-profile UDP_ONLY.xml --each
    kill %1; python benchmarks/discovery_race.py d.pcap --domain 137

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
          'answer to it (us); the newcomer knows the running participant (ms), from')
    lost = 0
    for newcomer in newcomers:
        t0 = first_seen[newcomer]
        peer = max((p for p in running if first_seen.get(p, -1.0) <= t0),
                   key=lambda p: first_seen[p])
        sends = [r[0] for r in rows if r[3] == newcomer and announcement(r)]
        # what the running participant told it: the answer, then its periodic announcements
        told = [r[0] for r in rows if r[3] == peer and r[0] >= t0 and 'DATA(p)' in r[4]
                and '[UD]' not in r[4] and (r[1] == newcomer_port or announcement(r))]
        known = next((r[0] for r in rows if r[3] == newcomer and r[1] == running_port), None)
        second = sends[1] - t0 if len(sends) > 1 else float('nan')
        answer = told[0] - t0 if told else float('nan')
        source = [t for t in told if known is not None and t <= known]
        if known is None:
            verdict = 'nothing in the capture'
        elif source[-1] == told[0]:
            verdict = 'the answer'
        else:
            verdict = f'an announcement {(source[-1] - t0) * 1e3:.0f} ms after (answer lost)'
        lost += verdict.endswith('(answer lost)')
        print(f'{second * 1e6:6.0f}; {answer * 1e6:6.0f}; '
              f'{(known - t0) * 1e3 if known is not None else float("nan"):8.1f}, {verdict}')
    print(f'{lost} of {len(newcomers)} first answers lost')
    return 0


if __name__ == '__main__':
    sys.exit(main())
