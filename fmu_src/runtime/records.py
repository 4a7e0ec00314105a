"""The little-endian record container the FMU's C core reads (fmu_src/c/records.h), and the parameter digest.

A container is a 24-byte header, then ``count`` records::

    magic[8]  u32 version  u32 count  u64 payload_length
    record:   u32 tag  u64 length  payload[length]

Strings are u32 length + UTF-8; arrays plain little-endian numbers. The plan (plan_format.py), the model table
(fmu_src/packaging/model_table.py) and the builder's request use it. Numpy-free: the build and the builder
import it before anything else.
"""
from __future__ import annotations

import struct
import zlib
from typing import Iterator, List, Sequence, Tuple

HEADER = 24
FNV_OFFSET = 0xcbf29ce484222325
FNV_PRIME = 0x100000001b3
#: FMI variable types as the core numbers them (fmu_src/c/model.h)
TYPES = {float: 1, int: 2, bool: 3, str: 4}
REAL, INTEGER, BOOLEAN, STRING = 1, 2, 3, 4
#: FMI 3.0 only: a structural parameter (UInt64, read and written as an i64) and a Float64 array
UINT64, REAL_ARRAY = 5, 6


def type_code(var) -> int:
    """The core's type of a declared variable (``variables.Var``)."""
    if var.kind == "structural":
        return UINT64
    return REAL_ARRAY if var.dimension else TYPES[var.type]


def fnv1a(data: bytes, h: int = FNV_OFFSET) -> int:
    for byte in data:
        h = ((h ^ byte) * FNV_PRIME) & 0xFFFFFFFFFFFFFFFF
    return h


def string(text: str) -> bytes:
    data = text.encode("utf-8")
    if b"\0" in data:
        raise ValueError(f"a string with a NUL character cannot be written: {text!r}")
    return struct.pack("<I", len(data)) + data


def value(type_code: int, v) -> bytes:
    """A value as the core reads it: f64 (Real), i64 (Integer, Boolean), string."""
    if type_code == REAL:
        return struct.pack("<d", float(v))
    if type_code == STRING:
        return string(str(v))
    return struct.pack("<q", int(v))


def params_digest(params: Sequence[Tuple[int, int, object]]) -> int:
    """The digest of the parameters (value reference, type code, value) in value-reference order, as the
    core computes it (fmu_src/c/model.c, params_digest): FNV-1a over u32 vr, u8 type, value."""
    h = FNV_OFFSET
    for vr, type_code, v in sorted(params, key=lambda p: p[0]):
        h = fnv1a(struct.pack("<IB", vr, type_code) + value(type_code, v), h)
    return h


class Container:
    """Records in the order they are added; ``bytes()`` writes the container (with a checksum record last
    when ``checksum_tag`` is given: the CRC-32 (zlib's) of every byte before it, as a u64)."""

    def __init__(self, magic: bytes, version: int = 1, checksum_tag: int = 0):
        assert len(magic) == 8
        self.magic, self.version, self.checksum_tag = magic, version, checksum_tag
        self.records: List[Tuple[int, bytes]] = []

    def add(self, tag: int, payload: bytes):
        self.records.append((tag, bytes(payload)))

    def __bytes__(self) -> bytes:
        body = b"".join(struct.pack("<IQ", tag, len(p)) + p for tag, p in self.records)
        count = len(self.records) + (1 if self.checksum_tag else 0)
        length = len(body) + (20 if self.checksum_tag else 0)
        data = self.magic + struct.pack("<IIQ", self.version, count, length) + body
        if self.checksum_tag:
            data += struct.pack("<IQQ", self.checksum_tag, 8, zlib.crc32(data))
        return data


def read_container(data: bytes, magic: bytes) -> Tuple[int, List[Tuple[int, bytes]]]:
    """(version, [(tag, payload)]) of a container; ValueError if it is not one."""
    if len(data) < HEADER or data[:8] != magic:
        raise ValueError(f"not a {magic.decode()} container ({len(data)} bytes)")
    version, count, length = struct.unpack_from("<IIQ", data, 8)
    if length != len(data) - HEADER:
        raise ValueError(f"{magic.decode()}: {len(data)} bytes, the header says {length + HEADER}")
    records, off = [], HEADER
    for _ in range(count):
        tag, n = struct.unpack_from("<IQ", data, off)
        off += 12
        if off + n > len(data):
            raise ValueError(f"{magic.decode()}: record {tag} truncated")
        records.append((tag, data[off:off + n]))
        off += n
    return version, records


class Reader:
    """Sequential reads from one payload."""

    def __init__(self, data: bytes):
        self.data, self.off = data, 0

    def take(self, fmt: str):
        out = struct.unpack_from("<" + fmt, self.data, self.off)
        self.off += struct.calcsize("<" + fmt)
        return out[0] if len(out) == 1 else out

    def string(self) -> str:
        n = self.take("I")
        text = self.data[self.off:self.off + n].decode("utf-8")
        self.off += n
        return text

    def value(self, type_code: int):
        if type_code == REAL:
            return self.take("d")
        if type_code == STRING:
            return self.string()
        return self.take("q")


def iter_tags(records, tag: int) -> Iterator[bytes]:
    return (p for t, p in records if t == tag)
