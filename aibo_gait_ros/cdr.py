"""The per-frame topics as CDR bytes: publish pre-serialized messages, read only the fields used.

Measured on this machine kind (one publisher, two subscriber processes, Fast DDS over shared
memory): ``Publisher.publish`` of a JointState object costs
72–105 µs of CPU, of an Odometry 100–130 µs; the same messages as bytes (``publish`` hands
``bytes`` to ``publish_raw``) 15–32 µs. A subscription builds a message object per message:
68 µs for a JointState, 154 µs for a StepPhase, 227 µs for an Odometry. In the learn graph
``publish`` was half of the bridge's and the engine's CPU, and building the incoming
messages most of the other nodes'.

:class:`CdrTemplate` is one message serialized once (XCDR1 little endian: the 4-byte
encapsulation header, then every field aligned to its own size counted from after the
header, strings as a uint32 length with the NUL, sequences as a uint32 count). It records
where each field landed. The fields that change from frame to frame (stamps, joint angles,
contacts, twists) are written into a copy with ``struct.pack_into``; the rest (joint names,
frame ids, covariances) stay as serialized. The constructor reads its bytes back with
``rclpy.serialization.deserialize_message`` and raises :class:`CdrError` unless that gives the
same message, so a layout this module gets wrong cannot reach a topic. (The bytes are not
compared with ``serialize_message``'s: Fast CDR leaves its padding bytes uninitialised and
appends up to 8 more.) The fields named must keep their size: fixed-size fields, or sequences
whose length does not change. A new length, or a string of another length before them, needs
a new template (:class:`TemplateCache`).

:class:`CdrReader` reads the fields a callback needs from a raw subscription's bytes and
returns them as a view with the message's attribute paths (nodes.common.subscribe_fields).
"""
from __future__ import annotations

import importlib
import re
import struct
from collections import OrderedDict
from typing import Any, Callable, Hashable, Sequence

from rclpy.serialization import deserialize_message

__all__ = ['CdrError', 'CdrReader', 'CdrTemplate', 'TemplateCache', 'layout']

#: ROS IDL primitive -> struct code (sizes are struct's standard sizes)
_PRIMITIVES = {
    'boolean': '?', 'byte': 'B', 'octet': 'B', 'char': 'B', 'uint8': 'B', 'int8': 'b',
    'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q', 'int64': 'q',
    'float': 'f', 'double': 'd', 'float32': 'f', 'float64': 'd',
}
_SEQ = re.compile(r'^sequence<(.+?)(?:,\s*\d+)?>$')
_ARRAY = re.compile(r'^(.+)\[(\d+)\]$')
_STRING = re.compile(r'^string(?:<=\d+)?$')
_HEADER = b'\x00\x01\x00\x00'          # CDR little endian, no options


class CdrError(ValueError):
    """A message this module cannot lay out as rclpy does (an unsupported field type, a
    layout rclpy does not read back), or bytes it cannot read (truncated, not CDR)."""


def _nested_type(name: str) -> type:
    pkg, _, cls = name.partition('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray()
        self.fields: dict[str, tuple[int, str]] = {}   # path -> (offset, struct codes)
        self.merged: set[str] = set()                  # paths of nested messages in fields
        self.strings: set[str] = set()                 # paths of strings (never in fields)

    def align(self, n: int) -> None:
        self.buf.extend(b'\x00' * (-len(self.buf) % n))

    def prim(self, code: str, values: Sequence[Any], path: str) -> None:
        size = struct.calcsize('<' + code)
        self.align(size)
        self.fields[path] = (len(self.buf), code * len(values))
        self.buf.extend(struct.pack(f'<{len(values)}{code}', *values))

    def string(self, s: str) -> None:
        raw = s.encode('utf-8') + b'\x00'
        self.align(4)
        self.buf.extend(struct.pack('<I', len(raw)))
        self.buf.extend(raw)

    def value(self, typ: str, v: Any, path: str) -> None:
        if typ in _PRIMITIVES:
            self.prim(_PRIMITIVES[typ], [v], path)
        elif _STRING.match(typ):
            self.strings.add(path)
            self.string(v)
        elif m := _SEQ.match(typ):
            self.align(4)
            self.buf.extend(struct.pack('<I', len(v)))
            self.items(m.group(1), v, path)
        elif m := _ARRAY.match(typ):
            self.items(m.group(1), v, path)
        elif '/' in typ:
            self.message(v, path)
        else:
            raise CdrError(f'{path}: field type {typ!r} is not supported')

    def items(self, typ: str, values: Sequence[Any], path: str) -> None:
        if typ in _PRIMITIVES:
            if len(values):
                self.prim(_PRIMITIVES[typ], list(values), path)
            else:
                self.fields[path] = (len(self.buf), '')
            return
        start = len(self.buf)
        for i, v in enumerate(values):
            self.value(typ, v, f'{path}[{i}]')
            if '/' in typ:
                self._merge(f'{path}[{i}]')
        # a sequence of messages of uniform primitives (builtin_interfaces/Time[]) is one block:
        # one field for all its elements
        elements = [self.fields.get(f'{path}[{i}]') for i in range(len(values))]
        if elements and all(e is not None for e in elements):
            offset, end = elements[0][0], elements[0][0]
            for off, code in elements:
                if off != end:
                    return
                end += struct.calcsize('<' + code)
            self.fields[path] = (offset, ''.join(code for _, code in elements))
        elif not elements and '/' in typ:
            self.fields[path] = (start, '')

    def message(self, msg: Any, path: str = '') -> None:
        for name, typ in msg.get_fields_and_field_types().items():
            sub = f'{path}.{name}' if path else name
            self.value(typ, getattr(msg, name), sub)
            if '/' in typ and not _SEQ.match(typ) and not _ARRAY.match(typ):
                self._merge(sub)

    def _merge(self, path: str) -> None:
        """Record a nested message as one field if its primitives lie back to back."""
        inner = [(off, code) for p, (off, code) in self.fields.items()
                 if p.startswith(path + '.') and p not in self.merged]
        if not inner or any(p.startswith(path + '.') for p in self.strings):
            return
        inner.sort()
        end = inner[0][0]
        for off, code in inner:
            if off != end:
                return                          # padding or a string inside: not one block
            end += struct.calcsize('<' + code)
        self.fields[path] = (inner[0][0], ''.join(code for _, code in inner))
        self.merged.add(path)


def layout(msg: Any) -> tuple[bytes, dict[str, tuple[int, str]]]:
    """``msg`` as CDR bytes (encapsulation header included) and, per field path
    (``header.stamp``, ``position``, ``twist.twist.linear.x``), its byte offset and struct
    codes. Nested messages whose primitives are contiguous appear as one field."""
    w = _Writer()
    w.message(msg)
    body = bytes(w.buf)
    return _HEADER + body, {p: (off + len(_HEADER), code) for p, (off, code) in w.fields.items()}


class CdrTemplate:
    """``msg`` serialized once; :meth:`pack` writes the ``fields`` named (in that order, each
    given as a flat sequence of its values, a single value for a scalar; a sequence of one
    value may come either way) into a copy."""

    def __init__(self, msg: Any, fields: Sequence[str]) -> None:
        data, where = layout(msg)
        try:
            back = deserialize_message(data, type(msg))
        except Exception as e:   # noqa: BLE001 - rclpy raises plain RuntimeErrors
            raise CdrError(f'{type(msg).__name__}: rclpy cannot read this layout: {e}') from e
        if back != msg:
            raise CdrError(f'{type(msg).__name__}: CDR layout differs from rclpy\'s')
        missing = [f for f in fields if f not in where]
        if missing:
            raise CdrError(f'{type(msg).__name__}: no contiguous field {missing}')
        self._data = bytearray(data)
        self._packers: list[tuple[Callable[..., None], int, int]] = []
        for f in fields:
            off, code = where[f]
            st = struct.Struct('<' + code)
            self._packers.append((st.pack_into, off, len(code)))

    def pack(self, *values: Any) -> bytes:
        if len(values) != len(self._packers):
            raise CdrError(f'{len(values)} values for {len(self._packers)} fields')
        buf = self._data
        for (pack_into, off, n), v in zip(self._packers, values):
            if n == 1 and not hasattr(v, '__len__'):   # a scalar, not a sequence of one
                pack_into(buf, off, v)
            else:
                pack_into(buf, off, *v)
        return bytes(buf)


class TemplateCache:
    """Templates keyed by whatever changes their layout (a gait id's length, a frame id); the
    ``size`` most recent are kept."""

    def __init__(self, build: Callable[[Hashable], CdrTemplate], size: int = 4) -> None:
        self._build = build
        self._size = size
        self._cache: OrderedDict[Hashable, CdrTemplate] = OrderedDict()

    def get(self, key: Hashable) -> CdrTemplate:
        t = self._cache.get(key)
        if t is None:
            t = self._cache[key] = self._build(key)
            while len(self._cache) > self._size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return t


# ---------------------------------------------------------------------------------------------
# Reading: the fields a callback needs, without building the message object
# ---------------------------------------------------------------------------------------------
#
# rclpy builds a Python message object for every message a subscription takes: measured here
# 68 µs for a JointState with 12 names, 154 µs for a StepPhase, 227 µs for an Odometry (its
# nested messages and covariance arrays). A raw subscription gets the CDR bytes instead, and
# a CdrReader takes out only the fields named, as a read-only view with the message's
# attribute paths (``view.header.stamp.sec``, ``view.position``), so that the conversions
# written for messages read it unchanged.

_STR, _SEQ_OP, _PRIM, _SEQ_STR, _SEQ_MSG = 0, 1, 2, 3, 4


def _ops(msg_type: type, prefix: str = '') -> list[tuple]:
    """The fields of ``msg_type`` in wire order: (kind, path, struct code, alignment, leaves),
    leaves being (leaf path, first value, number of values) of a primitive op. A nested
    message whose primitives all have one size is one op: there is no padding inside it,
    wherever it starts."""
    out: list[tuple] = []
    for name, typ in msg_type.get_fields_and_field_types().items():
        path = f'{prefix}{name}'
        if typ in _PRIMITIVES:
            c = _PRIMITIVES[typ]
            out.append((_PRIM, path, c, struct.calcsize('<' + c), ((path, 0, 1),)))
        elif _STRING.match(typ):
            out.append((_STR, path, '', 4, ()))
        elif (m := _SEQ.match(typ)) or (m := _ARRAY.match(typ)):
            inner = m.group(1)
            if _STRING.match(inner) and typ.startswith('sequence<'):
                out.append((_SEQ_STR, path, '', 4, ()))
                continue
            if '/' in inner and typ.startswith('sequence<'):
                # a sequence of messages of one primitive size (builtin_interfaces/Time[]):
                # read as one flat tuple of their values, element after element
                element = _nested_type(inner)
                sub = _ops(element)
                sizes = {op[3] for op in sub}
                if sub and all(op[0] == _PRIM for op in sub) and len(sizes) == 1:
                    out.append((_SEQ_OP, path, ''.join(op[2] for op in sub), sizes.pop(), ()))
                else:
                    # any other message (trajectory_msgs/JointTrajectoryPoint): element by
                    # element, each read whole into a view of its own
                    out.append((_SEQ_MSG, path, '', 4, element))
                continue
            if inner not in _PRIMITIVES:
                raise CdrError(f'{path}: {typ} is not supported')
            c = _PRIMITIVES[inner]
            if typ.startswith('sequence<'):
                out.append((_SEQ_OP, path, c, struct.calcsize('<' + c), ()))
            else:
                n = int(m.group(2))
                out.append((_PRIM, path, c * n, struct.calcsize('<' + c), ((path, 0, -n),)))
        elif '/' in typ:
            sub = _ops(_nested_type(typ), path + '.')
            sizes = {op[3] for op in sub}
            if sub and all(op[0] == _PRIM for op in sub) and len(sizes) == 1:
                leaves, k = [], 0
                for op in sub:
                    leaves.extend((leaf, k + first, n) for leaf, first, n in op[4])
                    k += len(op[2])
                out.append((_PRIM, path, ''.join(op[2] for op in sub), sizes.pop(),
                            tuple(leaves)))
            else:
                out.extend(sub)
        else:
            raise CdrError(f'{path}: field type {typ!r} is not supported')
    return out


class _View:
    """Read-only attribute view of flat ``{dotted path: value}``."""

    __slots__ = ('_v', '_p')

    def __init__(self, values: dict[str, Any], prefix: str = '') -> None:
        self._v, self._p = values, prefix

    def __getattr__(self, name: str) -> Any:
        key = self._p + name
        v = self._v
        if key in v:
            return v[key]
        if key + '.' in v:                      # marker: a nested message was read
            return _View(v, key + '.')
        raise AttributeError(f'{key!r} was not read from the message')


def _markers(path: str) -> list[str]:
    parts = path.split('.')
    return ['.'.join(parts[:i]) + '.' for i in range(1, len(parts))]


class CdrReader:
    """Reads the ``fields`` (dotted paths: ``header.stamp``, ``position``, ``requested``) of
    ``msg_type``'s CDR bytes; :meth:`read` returns a view with the message's attribute paths.
    Sequences and arrays come back as tuples, strings as str; a sequence of messages of one
    primitive size (``builtin_interfaces/Time[]``) as one flat tuple of its elements' values
    (sec, nanosec, sec, nanosec, ...); a sequence of any other message as a tuple of views of
    its elements, each read whole. Reading stops after the last field asked for; whatever it
    reads up to there must be well-formed plain little-endian CDR, or :class:`CdrError` says
    what is not: an encapsulation header other than ``00 01``, bytes that end before the
    fields, a count or length beyond the bytes, a string that is not UTF-8 or not one
    NUL-terminated C string, a boolean byte other than 0 or 1."""

    def __init__(self, msg_type: type, fields: Sequence[str]) -> None:
        self.msg_type = msg_type
        ops = _ops(msg_type)

        def wanted(path: str) -> bool:
            return any(path == f or path.startswith(f + '.') for f in fields)
        paths = [op[1] for op in ops] + [leaf[0] for op in ops if op[0] != _SEQ_MSG
                                          for leaf in op[4]]
        missing = [f for f in fields
                   if not any(p == f or p.startswith(f + '.') for p in paths)]
        if missing:
            raise CdrError(f'{msg_type.__name__} has no field {missing}')
        self._ops: list[tuple] = []
        markers: set[str] = set()
        for kind, path, code, size, leaves in ops:
            if kind == _SEQ_MSG:
                element = CdrReader._whole(leaves)
                self._ops.append((kind, path, code, size, element, wanted(path), (), ()))
                if wanted(path):
                    markers.update(_markers(path))
                continue
            keep_leaves = tuple(leaf for leaf in leaves if wanted(leaf[0]))
            keep = bool(keep_leaves) if kind == _PRIM else wanted(path)
            for p in ([leaf[0] for leaf in keep_leaves] if kind == _PRIM else [path] * keep):
                markers.update(_markers(p))
            st = struct.Struct('<' + code) if kind == _PRIM else None
            # where the booleans of a primitive op lie (a merged op has fields of one size)
            bools = tuple(i for i, c in enumerate(code) if c == '?') if kind == _PRIM else ()
            self._ops.append((kind, path, code, size, st, keep, keep_leaves, bools))
        last = max(i for i, op in enumerate(self._ops) if op[5])
        self._ops = self._ops[:last + 1]
        self._markers = dict.fromkeys(markers)
        self._strings: dict[str, tuple[bytes, tuple[str, ...], int]] = {}

    @staticmethod
    def _whole(msg_type: type) -> 'CdrReader':
        """A reader of every field of ``msg_type`` (the elements of a sequence of it)."""
        return CdrReader(msg_type, list(msg_type.get_fields_and_field_types()))

    def read(self, data: bytes) -> _View:
        try:
            return _View(self._read(data))
        except (struct.error, UnicodeDecodeError) as e:
            raise CdrError(f'{self.msg_type.__name__}: {len(data)} bytes cannot be read: '
                           f'{e}') from e

    def _read(self, data: bytes) -> dict[str, Any]:
        # the encapsulation: 00 01 is plain CDR, little endian (what every ROS 2 publisher
        # writes); big endian, parameter lists and XCDR2 (other alignment rules) are refused.
        # Bytes 2 and 3 are options, ignored.
        if len(data) < 4 or data[0] != 0 or data[1] != 1:
            raise CdrError(f'{self.msg_type.__name__}: not plain little-endian CDR '
                           f'(encapsulation header {bytes(data[:4]).hex() or "missing"})')
        out = dict(self._markers)
        self._parse(data, 0, out)               # offsets in the body, after the 4-byte header
        return out

    def _parse(self, data: bytes, o: int, out: dict[str, Any]) -> int:
        """This reader's fields from body offset ``o`` into ``out``; the offset after them."""
        end = len(data) - 4
        unpack = struct.unpack_from
        for kind, path, code, size, st, keep, leaves, bools in self._ops:
            o += -o % (size if kind == _PRIM else 4)
            if kind == _PRIM:
                if keep:
                    vals = st.unpack_from(data, o + 4)
                    for i in bools:
                        if data[o + 4 + i] > 1:
                            raise CdrError(f'{self.msg_type.__name__}.{path}: boolean byte '
                                           f'{data[o + 4 + i]} (0 or 1 expected)')
                    for leaf, first, n in leaves:
                        out[leaf] = vals[first] if n == 1 else vals[first:first - n]
                o += st.size
            elif kind == _STR:
                (n,) = unpack('<I', data, o + 4)
                self._check_string(data, o, n, end, path)
                if keep:
                    out[path] = bytes(data[o + 8:o + 7 + n]).decode('utf-8')
                o += 4 + n
            elif kind == _SEQ_STR:
                (n,) = unpack('<I', data, o + 4)
                o += 4
                # names repeat message after message: a sequence equal to the last one read
                # (the same bytes) is neither walked nor decoded again
                cached = self._strings.get(path)
                if cached is not None and cached[2] == n and data.startswith(cached[0], o + 4):
                    o += len(cached[0])
                    if keep:
                        out[path] = cached[1]
                    continue
                start, spans = o, []
                if n > end:
                    raise CdrError(f'{self.msg_type.__name__}.{path}: {n} strings do not fit '
                                   f'in {len(data)} bytes')
                for _ in range(n):
                    o += -o % 4
                    (k,) = unpack('<I', data, o + 4)
                    self._check_string(data, o, k, end, path)
                    spans.append((o + 8, o + 7 + k))
                    o += 4 + k
                items = tuple(bytes(data[a:b]).decode('utf-8') for a, b in spans)
                self._strings[path] = (bytes(data[start + 4:o + 4]), items, n)
                if keep:
                    out[path] = items
            elif kind == _SEQ_MSG:
                (n,) = unpack('<I', data, o + 4)
                o += 4
                if n > end:
                    raise CdrError(f'{self.msg_type.__name__}.{path}: {n} elements do not '
                                   f'fit in {len(data)} bytes')
                views = []
                for _ in range(n):
                    values = dict(st._markers)
                    o = st._parse(data, o, values)
                    views.append(_View(values))
                if keep:
                    out[path] = tuple(views)
            else:
                (n,) = unpack('<I', data, o + 4)
                o += 4
                if n:
                    o += -o % size
                    nbytes = n * size * len(code)
                    if o + nbytes > end:
                        raise CdrError(f'{self.msg_type.__name__}.{path}: {n} elements do '
                                       f'not fit in {len(data)} bytes')
                    if keep:
                        out[path] = unpack('<' + code * n, data, o + 4)
                        if code == '?' and data[o + 4:o + 4 + n].translate(None, b'\x00\x01'):
                            raise CdrError(f'{self.msg_type.__name__}.{path}: a boolean byte '
                                           'other than 0 or 1')
                    o += nbytes
                elif keep:
                    out[path] = ()
        return o

    def _check_string(self, data: bytes, o: int, n: int, end: int, path: str) -> None:
        """A CDR string at body offset ``o``: its length ``n`` counts its bytes and the one
        NUL that ends them, and they all lie inside the buffer."""
        where = f'{self.msg_type.__name__}.{path}'
        if n == 0 or o + 4 + n > end:
            raise CdrError(f'{where}: a string of {n} bytes does not fit in {len(data)} bytes')
        if data[o + 7 + n] != 0:
            raise CdrError(f'{where}: a string of {n} bytes does not end with its NUL')
        if data.find(b'\x00', o + 8, o + 7 + n) != -1:
            raise CdrError(f'{where}: a string of {n} bytes holds a NUL before its end')
