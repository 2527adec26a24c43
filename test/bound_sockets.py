"""The IP sockets a process holds and the addresses they are bound to, read from /proc.

A process's open sockets are the ``socket:[inode]`` links in ``/proc/<pid>/fd``; the kernel's
tables ``/proc/<pid>/net/{udp,udp6,tcp,tcp6}`` (of that process's network namespace) give each
inode's local and remote address. Nothing is installed for this (no ``ss``, no ``lsof``).
"""
from __future__ import annotations

import ipaddress
import os
import socket
import struct
from dataclasses import dataclass
from pathlib import Path

TABLES = ('udp', 'udp6', 'tcp', 'tcp6')
#: the kernel's TCP state numbers (include/net/tcp_states.h) that this listing names
TCP_STATES = {'01': 'ESTABLISHED', '0A': 'LISTEN'}


@dataclass(frozen=True)
class BoundSocket:
    """One IP socket of a process: its table (udp, udp6, tcp, tcp6), local and remote end."""

    pid: int
    table: str
    local: str
    port: int
    remote: str
    remote_port: int
    state: str
    inode: int

    @property
    def loopback(self) -> bool:
        """Bound to a loopback address (127.0.0.0/8, ::1, or IPv4-mapped 127.x)."""
        addr = ipaddress.ip_address(self.local)
        if isinstance(addr, ipaddress.IPv6Address) and addr.ipv4_mapped is not None:
            addr = addr.ipv4_mapped
        return addr.is_loopback

    def __str__(self) -> str:
        return f'pid {self.pid} {self.table} {self.local}:{self.port} ({self.state})'


def _address(hex_addr: str) -> str:
    """The kernel's hex form (32-bit words in host byte order) as a printable address."""
    raw = bytes.fromhex(hex_addr)
    words = struct.unpack(f'={len(raw) // 4}I', raw)
    packed = b''.join(struct.pack('!I', w) for w in words)
    family = socket.AF_INET if len(packed) == 4 else socket.AF_INET6
    return socket.inet_ntop(family, packed)


def socket_inodes(pid: int) -> set[int]:
    """The inodes of every socket (of any family) among ``pid``'s open file descriptors."""
    out = set()
    fd_dir = Path(f'/proc/{pid}/fd')
    for fd in os.listdir(fd_dir):
        try:
            target = os.readlink(fd_dir / fd)
        except OSError:          # closed since the listing
            continue
        if target.startswith('socket:['):
            out.add(int(target[len('socket:['):-1]))
    return out


def table_rows(pid: int) -> dict[int, tuple[str, list[str]]]:
    """inode -> (table, fields) for every row of ``pid``'s network namespace's IP tables."""
    rows: dict[int, tuple[str, list[str]]] = {}
    for table in TABLES:
        path = Path(f'/proc/{pid}/net/{table}')
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            rows[int(fields[9])] = (table, fields)
    return rows


def ip_sockets(pid: int) -> list[BoundSocket]:
    """Every UDP and TCP socket (IPv4 and IPv6) that ``pid`` holds open."""
    rows = table_rows(pid)
    out = []
    for inode in sorted(socket_inodes(pid)):
        if inode not in rows:    # a Unix or netlink socket, or closed meanwhile
            continue
        table, fields = rows[inode]
        local, port = fields[1].split(':')
        remote, remote_port = fields[2].split(':')
        state = TCP_STATES.get(fields[3], fields[3]) if table.startswith('tcp') else 'udp'
        out.append(BoundSocket(pid, table, _address(local), int(port, 16), _address(remote),
                               int(remote_port, 16), state, inode))
    return out


def descendants(pid: int) -> list[int]:
    """``pid`` and every process below it, read from /proc/<pid>/task/*/children."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f'/proc/{p}/task').glob('*'):
            try:
                todo += [int(c) for c in (task / 'children').read_text().split()]
            except OSError:      # the task or process ended meanwhile
                continue
    return out


def command_line(pid: int) -> str:
    """The process's command line, spaces between arguments ('' once it has ended)."""
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode().strip()
    except OSError:
        return ''
