"""Two Linux network namespaces joined by a veth pair: two machines on one, for DDS tests.

Each namespace has its own loopback and one end of the veth pair; the pair's addresses
(a /30) exist only between the two, and the veth is created inside the first namespace with
its peer inside the second, so no end ever appears in the machine's own namespace and no
packet can leave the pair. A process started with :meth:`NetnsPair.command` sees only its
namespace's ``lo`` and veth end. Deleting a namespace deletes its veth end (and with it the
pair); :meth:`NetnsPair.delete` first kills what still runs inside (only this test's
processes can be there).
"""
from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

#: the counters of /sys/class/net/<dev>/statistics that the tests read
COUNTERS = ('rx_packets', 'tx_packets', 'rx_bytes', 'tx_bytes')
#: s to wait for both veth ends to be running (carrier up) after ``ip link set up``
RUNNING_TIMEOUT = 10.0


class NetnsError(RuntimeError):
    """A namespace or the veth pair could not be made (the reason is ip's message)."""


def unavailable() -> str | None:
    """None if namespaces can be made here, else why not (the test's skip reason)."""
    if os.geteuid() != 0:
        return 'network namespaces need root (ip netns add)'
    if shutil.which('ip') is None:
        return 'no ip command (iproute2) on PATH'
    return None


def _ip(*args: str) -> str:
    r = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        raise NetnsError(f'ip {" ".join(args)}: {(r.stderr or r.stdout).strip()}')
    return r.stdout


@dataclass
class NetnsPair:
    """Namespaces ``names[i]`` with veth end ``veths[i]`` at ``addresses[i]`` (/30)."""

    names: tuple[str, str]
    veths: tuple[str, str]
    addresses: tuple[str, str]
    made: list[str] = field(default_factory=list)

    def command(self, i: int, cmd: list[str]) -> list[str]:
        """``cmd`` run inside namespace i."""
        return ['ip', 'netns', 'exec', self.names[i], *cmd]

    def links(self, i: int) -> list[str]:
        """The names of every network device in namespace i."""
        out = _ip('-n', self.names[i], '-o', 'link', 'show')
        # "2: avxxxxa@if2: <...>": the name, without the peer's index
        return [line.split(':')[1].strip().split('@')[0] for line in out.splitlines()]

    def running(self, i: int) -> bool:
        """Namespace i's veth end is running: operational state UP, not just set up."""
        out = _ip('-n', self.names[i], '-o', 'link', 'show', 'dev', self.veths[i])
        return ' state UP ' in out

    def counters(self, i: int) -> dict[str, int]:
        """Namespace i's veth end's statistics, read in the namespace (``ip netns exec``
        mounts that namespace's /sys)."""
        stats = f'/sys/class/net/{self.veths[i]}/statistics'
        out = _ip('netns', 'exec', self.names[i], 'cat', *(f'{stats}/{c}' for c in COUNTERS))
        return dict(zip(COUNTERS, (int(v) for v in out.split())))

    def delete(self) -> None:
        """Kill what still runs in the namespaces, then delete them (and so the veth)."""
        for name in self.made:
            with contextlib.suppress(NetnsError):
                for pid in _ip('netns', 'pids', name).split():
                    with contextlib.suppress(ProcessLookupError, ValueError):
                        os.kill(int(pid), signal.SIGKILL)
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:
                with contextlib.suppress(NetnsError):
                    if not _ip('netns', 'pids', name).split():
                        break
                time.sleep(0.1)
            with contextlib.suppress(NetnsError):
                _ip('netns', 'delete', name)
        self.made.clear()


def make_pair() -> NetnsPair:
    """Two fresh namespaces with unique names, joined by a veth pair, ``lo`` up in both.

    Raises NetnsError (having deleted whatever it made) when any step fails."""
    tag = f'{os.getpid() % 100000}{secrets.token_hex(2)}'
    x, y = 128 + secrets.randbelow(126), secrets.randbelow(64) * 4
    pair = NetnsPair(names=(f'aibo-{tag}-a', f'aibo-{tag}-b'),
                     veths=(f'av{tag}a'[:15], f'av{tag}b'[:15]),
                     addresses=(f'10.{x}.{y}.1', f'10.{x}.{y}.2'))
    try:
        for name in pair.names:
            _ip('netns', 'add', name)
            pair.made.append(name)
        a, b = pair.names
        _ip('-n', a, 'link', 'add', pair.veths[0], 'type', 'veth',
            'peer', 'name', pair.veths[1], 'netns', b)
        for name, veth, address in zip(pair.names, pair.veths, pair.addresses):
            # IPv4 only on the veth, so its counters count DDS and ARP, no IPv6 neighbour
            # discovery (namespace-local sysctl, read through the namespace's /proc)
            v6 = Path(f'/proc/sys/net/ipv6/conf/{veth}/disable_ipv6')
            _ip('netns', 'exec', name, 'sh', '-c', f'test ! -e {v6} || echo 1 > {v6}')
            _ip('-n', name, 'addr', 'add', f'{address}/30', 'dev', veth)
            _ip('-n', name, 'link', 'set', 'lo', 'up')
            _ip('-n', name, 'link', 'set', veth, 'up')
        # A veth end set up is running (IFF_RUNNING) only once the kernel's link watcher has
        # seen the carrier, which it does at most once a second machine-wide: up to ~1 s
        # later. Fast DDS lists only running interfaces, once, when a participant is made;
        # one made in that window announces 127.0.0.1 and joins the multicast group on lo
        # only, for good, so the other namespace's writers never reach its readers.
        deadline = time.monotonic() + RUNNING_TIMEOUT
        while not (pair.running(0) and pair.running(1)):
            if time.monotonic() > deadline:
                raise NetnsError(f'the veth pair {pair.veths} is not running after '
                                 f'{RUNNING_TIMEOUT:.0f} s')
            time.sleep(0.05)
    except NetnsError:
        pair.delete()
        raise
    return pair


@contextlib.contextmanager
def pair_or_skip():
    """A :func:`make_pair` for a pytest fixture, deleted afterwards (also on failure); the test
    is skipped with the reason where namespaces cannot be made."""
    import pytest
    reason = unavailable()
    if reason:
        pytest.skip(reason)
    try:
        pair = make_pair()
    except NetnsError as exc:
        pytest.skip(f'network namespaces cannot be made here: {exc}')
    try:
        yield pair
    finally:
        pair.delete()
