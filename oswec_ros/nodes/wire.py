"""The lockstep step's messages as bytes: CDR encoding and decoding by ``struct``, for its critical path.

rclpy converts a message to its C struct and that to CDR on ``publish``, and back on a take:
10-20 us per FlapState or PtoCommand (measured), four times per lockstep step, all of it on the
step's critical path, and as much again for the plant's /clock, /power and /sea_state. A
publisher given ``bytes`` and a subscription made with ``raw=True`` skip those conversions; a
:class:`Layout` writes and reads the bytes (1-4 us). The layout is taken from the generated
message class (``get_fields_and_field_types``), so it follows the .msg files; what goes on the
wire decodes to the message rclpy would send (the same bytes but for the alignment padding, which
rclpy leaves unset; any subscriber reads it as usual: tests/test_wire.py checks both directions
against rclpy's own serialisation). String sequences are read as tuples, number sequences as lists.

The encoding is the DDS one of ROS 2 messages: a 4-byte encapsulation header (CDR, little
endian, written; either byte order read) and then plain CDR (XCDR1): each primitive aligned to
its size (8 at most) from the end of the header, a string as a uint32 length (its NUL included),
its UTF-8 bytes and a NUL, a sequence as a uint32 count and its elements.
"""

from __future__ import annotations

import collections
import functools
import struct

_CODES = {"boolean": "?", "uint8": "B", "int8": "b", "uint16": "H", "int16": "h",
          "uint32": "I", "int32": "i", "uint64": "Q", "int64": "q", "float": "f", "double": "d"}
_CDR_LE, _CDR_BE = b"\x00\x01", b"\x00\x00"
HEADER = _CDR_LE + b"\x00\x00"  # the encapsulation this module writes
_LENGTH = {"<": struct.Struct("<I"), ">": struct.Struct(">I")}


class WireError(ValueError):
    """Bytes that are not a message of the layout (truncated, another encoding, a bad length)."""


def _message_class(type_name: str):
    """'std_msgs/Header' -> the generated class."""
    import importlib

    package, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _leaves(msg_class, prefix=()):
    """(path, type) of every primitive, string and sequence field in wire order; nested messages flattened."""
    for name, kind in msg_class.get_fields_and_field_types().items():
        if "/" in kind:
            yield from _leaves(_message_class(kind), prefix + (name,))
        elif kind in _CODES or kind in ("string", "sequence<string>") or \
                (kind.startswith("sequence<") and kind[9:-1] in _CODES):
            yield prefix + (name,), kind
        else:
            raise TypeError(f"{msg_class.__name__}.{name}: type {kind} is not supported on the wire path")


class Layout:
    """The CDR layout of one message type: :meth:`encode` flat values in field order (nested
    messages flattened, e.g. FlapState: header.stamp.sec, header.stamp.nanosec, header.frame_id,
    run_id, step, pitch, ...), :meth:`decode` bytes to an object with the message's attributes."""

    def __init__(self, msg_class):
        self.msg_class = msg_class
        self.paths, self.kinds = zip(*_leaves(msg_class))
        self.ops = []  # ("prims", codes) | ("string",) | ("strings",) | ("seq", code)
        for kind in self.kinds:
            if kind in _CODES:
                if self.ops and self.ops[-1][0] == "prims":
                    self.ops[-1][1].append(_CODES[kind])
                else:
                    self.ops.append(("prims", [_CODES[kind]]))
            elif kind == "string":
                self.ops.append(("string",))
            elif kind == "sequence<string>":
                self.ops.append(("strings",))
            else:
                self.ops.append(("seq", _CODES[kind[9:-1]]))
        self._structs = {}  # (op index, offset mod 8, byte order) -> Struct of a run of primitives, padding included

    def _prims(self, index: int, offset: int, order: str) -> struct.Struct:
        key = (index, offset % 8, order)
        s = self._structs.get(key)
        if s is None:
            fmt, at = order, offset % 8
            for code in self.ops[index][1]:
                size = struct.calcsize(code)
                pad = -at % size
                fmt += "x" * pad + code
                at += pad + size
            s = self._structs[key] = struct.Struct(fmt)
        return s

    def encode(self, values) -> bytes:
        """The message's bytes (encapsulation header included) from its flat values."""
        return bytes(self._encode(values))

    def _encode(self, values, marks=None) -> bytearray:
        """The bytes; ``marks`` (a :class:`_Marks`) takes where the numbers and the fixed parts went."""
        out = bytearray(HEADER)
        it = iter(values)
        for index, op in enumerate(self.ops):
            kind = op[0]
            if kind == "prims":
                s = self._prims(index, len(out) - 4, "<")
                _mark_run(marks, len(out), s, len(op[1]))
                out += s.pack(*[next(it) for _ in op[1]])
            elif kind == "string":
                _put_string(out, next(it), marks)
            elif kind == "strings":
                items = next(it)
                _put_count(out, len(items), marks)
                for item in items:
                    _put_string(out, item, marks)
            else:
                items = next(it)
                _put_count(out, len(items), marks)
                if len(items):
                    _align(out, struct.calcsize(op[1]))
                    s = struct.Struct(f"<{len(items)}{op[1]}")
                    _mark_run(marks, len(out), s, len(items))
                    out += s.pack(*items)
        return out

    def encode_message(self, msg) -> bytes:
        """The bytes of a message object (or anything with its attributes)."""
        return self.encode(self.values_of(msg))

    def values_of(self, msg) -> list:
        """The flat values of a message object (or anything with its attributes)."""
        return [_get(msg, path) for path in self.paths]

    def decode_values(self, data: bytes) -> list:
        """The flat values of a message's bytes; :class:`WireError` if they are not one."""
        if len(data) < 4 or data[:2] not in (_CDR_LE, _CDR_BE):
            raise WireError(f"{self.msg_class.__name__}: not a CDR message (encapsulation {bytes(data[:4])!r})")
        order = "<" if data[:2] == _CDR_LE else ">"
        view, at, values = memoryview(data)[4:], 0, []
        try:
            for index, op in enumerate(self.ops):
                kind = op[0]
                if kind == "prims":
                    s = self._prims(index, at, order)
                    values.extend(s.unpack_from(view, at))
                    at += s.size
                elif kind == "string":
                    text, at = _get_string(view, at, order)
                    values.append(text)
                elif kind == "strings":
                    at += -at % 4
                    (count,), at = _LENGTH[order].unpack_from(view, at), at + 4
                    items = []
                    for _ in range(count):
                        text, at = _get_string(view, at, order)
                        items.append(text)
                    values.append(tuple(items))
                else:
                    at += -at % 4
                    (count,), at = _LENGTH[order].unpack_from(view, at), at + 4
                    if count:
                        at += -at % struct.calcsize(op[1])
                    s = struct.Struct(f"{order}{count}{op[1]}")
                    values.append(list(s.unpack_from(view, at)))
                    at += s.size
        except (struct.error, UnicodeDecodeError) as e:
            raise WireError(f"{self.msg_class.__name__}: truncated or malformed ({len(data)} bytes): {e}") from None
        return values

    def decode(self, data: bytes):
        """A message's bytes as an object with its attributes (nested ones for nested messages): a
        named tuple per message type, read-only."""
        return _build(self._plan, self.decode_values(data))

    @functools.cached_property
    def _plan(self):
        """How :func:`_build` nests the flat values: (class, [(first, end) of a run of the level's own
        values, or a nested plan]), from the leaf paths (nested messages are contiguous)."""
        return _plan(self.msg_class.__name__, list(enumerate(self.paths)))


def _plan(name, entries):
    fields, items = [], []
    while entries:
        index, path = entries[0]
        fields.append(path[0])
        if len(path) == 1:
            if items and isinstance(items[-1], list) and items[-1][1] == index:
                items[-1][1] = index + 1
            else:
                items.append([index, index + 1])
            entries = entries[1:]
        else:
            inner = [(i, p[1:]) for i, p in entries if p[0] == path[0]]
            items.append(_plan(path[0], inner))
            entries = entries[len(inner):]
    return collections.namedtuple(name, fields), [tuple(i) if isinstance(i, list) else i for i in items]


def _build(plan, values):
    cls, items = plan
    parts = []
    for item in items:
        if isinstance(item[0], int):
            parts.extend(values[item[0]:item[1]])
        else:
            parts.append(_build(item, values))
    return cls._make(parts)


class Frame:
    """The bytes of messages of one layout whose strings and sequence lengths are those of ``sample``
    (its flat values): only the numbers change from message to message. :meth:`pack` writes them in
    place (~1 us: e.g. a run's FlapStates, its run id and frame fixed); :meth:`unpack` reads them
    from a message with the same fixed parts (the same strings, so the same run), None otherwise."""

    def __init__(self, layout: Layout, sample):
        self.layout, self.sample = layout, list(sample)
        self.marks = _Marks()
        self.buf = layout._encode(self.sample, self.marks)
        #: the field of each number :meth:`pack` takes (a sequence's elements: its path, repeated)
        self.number_paths = [path for path, kind, value in zip(layout.paths, layout.kinds, self.sample)
                             for _ in range(len(value) if kind.startswith("sequence<") else 1)
                             if kind != "string" and kind != "sequence<string>"]
        self.count = len(self.number_paths)

    def pack(self, numbers) -> bytes:
        """The message with these numbers: every number field (and element of a number sequence) in
        wire order, e.g. FlapState: stamp sec, nanosec, step, pitch, ..."""
        if len(numbers) != self.count:
            raise ValueError(f"{self.count} numbers expected, got {len(numbers)}")
        buf, at = self.buf, 0
        for offset, s, n in self.marks.runs:
            s.pack_into(buf, offset, *numbers[at:at + n])
            at += n
        return bytes(buf)

    def unpack(self, data: bytes) -> list | None:
        """The numbers of ``data`` (as :meth:`pack` takes them) if its fixed parts (its strings and
        sequence lengths; not the alignment padding) are this frame's, else None. Bytes after the
        message (a writer's final padding) are ignored, as by :meth:`Layout.decode_values`."""
        if len(data) < len(self.buf) or data[:2] != _CDR_LE:
            return None
        for at, part in self.marks.fixed:
            if data[at:at + len(part)] != part:
                return None
        numbers = []
        for offset, s, _ in self.marks.runs:
            numbers.extend(s.unpack_from(data, offset))
        return numbers

    def values(self, numbers) -> list:
        """The flat values of the message with these numbers (the sample's strings)."""
        values = list(self.sample)
        for leaf, first, end, sequence in self._slots:
            if sequence:
                values[leaf] = list(numbers[first:end])
            else:
                values[leaf:leaf + end - first] = numbers[first:end]
        return values

    @functools.cached_property
    def _slots(self):
        """(first leaf, first number, end number, is a sequence) per run of scalar number leaves and per
        number sequence."""
        slots, at = [], 0
        for leaf, (kind, value) in enumerate(zip(self.layout.kinds, self.sample)):
            if kind in _CODES:
                if slots and not slots[-1][3] and slots[-1][0] + slots[-1][2] - slots[-1][1] == leaf:
                    slots[-1][2] += 1
                else:
                    slots.append([leaf, at, at + 1, False])
                at += 1
            elif kind.startswith("sequence<") and kind != "sequence<string>":
                slots.append([leaf, at, at + len(value), True])
                at += len(value)
        return [tuple(slot) for slot in slots]


class _Marks:
    """Where an encoding put its runs of numbers (offset, Struct, count) and its fixed parts (offset, bytes)."""

    def __init__(self):
        self.runs, self.fixed = [], []


def _mark_run(marks, offset, s, n):
    if marks is not None:
        marks.runs.append((offset, s, n))


def _put_count(out: bytearray, count: int, marks=None) -> None:
    _align(out, 4)
    if marks is not None:
        marks.fixed.append((len(out), _LENGTH["<"].pack(count)))
    out += _LENGTH["<"].pack(count)


class Reader:
    """Reads one message type's bytes as objects with the message's attributes (:meth:`Layout.decode`),
    by the fast path of a :class:`Frame` while the strings stay those of the last message."""

    def __init__(self, layout: Layout):
        self.layout, self.frame = layout, None

    def read(self, data: bytes):
        numbers = self.frame.unpack(data) if self.frame is not None else None
        if numbers is not None:
            return _build(self.layout._plan, self.frame.values(numbers))
        values = self.layout.decode_values(data)
        self.frame = Frame(self.layout, values)
        return _build(self.layout._plan, values)


def _get(msg, path):
    for name in path:
        msg = getattr(msg, name)
    return msg


def _align(out: bytearray, size: int) -> None:
    out += b"\x00" * (-(len(out) - 4) % size)


def _put_string(out: bytearray, text: str, marks=None) -> None:
    raw = text.encode()
    _align(out, 4)
    part = _LENGTH["<"].pack(len(raw) + 1) + raw + b"\x00"
    if marks is not None:
        marks.fixed.append((len(out), part))
    out += part


def _get_string(view, at: int, order: str):
    at += -at % 4
    (length,) = _LENGTH[order].unpack_from(view, at)
    end = at + 4 + length
    if length < 1 or end > len(view) or view[end - 1] != 0:
        raise struct.error(f"a string of length {length} at byte {at + 4} does not fit or lacks its NUL")
    return bytes(view[at + 4:end - 1]).decode(), end
