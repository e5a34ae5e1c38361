"""A minimal PX4 ULog writer for the tests (the file format of https://docs.px4.io/main/en/dev_log/ulog_file_format:
the header, the flag bits, one format and one subscription per topic, data messages): enough for pyulog to read the
topics a flight log holds, written here because a test may not download a real log."""

from __future__ import annotations

import struct
from pathlib import Path

FIELDS = {
    "camera_capture": [("uint64_t", "timestamp"), ("uint64_t", "timestamp_utc"), ("uint32_t", "seq"),
                       ("double", "lat"), ("double", "lon"), ("float", "alt"), ("float", "ground_distance"),
                       ("float[4]", "q"), ("int8_t", "result")],
    "camera_trigger": [("uint64_t", "timestamp"), ("uint64_t", "timestamp_utc"), ("uint32_t", "seq"),
                       ("bool", "feedback")],
    "vehicle_global_position": [("uint64_t", "timestamp"), ("double", "lat"), ("double", "lon"), ("float", "alt")],
}
"""The fields of the topics written (a subset of PX4's, in PX4's names and types)."""
_PACK = {"uint64_t": "Q", "uint32_t": "I", "double": "d", "float": "f", "int8_t": "b", "bool": "?"}


def _message(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _pack(fields: list[tuple[str, str]], row: dict) -> bytes:
    out = b""
    for ftype, name in fields:
        if ftype.endswith("]"):
            base, n = ftype[:-1].split("[")
            out += struct.pack("<" + _PACK[base] * int(n), *row.get(name, [0.0] * int(n)))
        else:
            out += struct.pack("<" + _PACK[ftype], row.get(name, 0))
    return out


def write_ulog(path: Path, topics: dict[str, list[dict]]) -> Path:
    """Write ``topics`` (``{name: [row, ...]}``, each row a mapping of :data:`FIELDS`' names to values) as a ULog."""
    data = b"ULog\x01\x12\x35\x01" + struct.pack("<Q", 0)
    data += _message(b"B", bytes(16) + struct.pack("<QQQ", 0, 0, 0))
    for name in topics:
        fmt = f"{name}:" + "".join(f"{t} {n};" for t, n in FIELDS[name])
        data += _message(b"F", fmt.encode())
    for msg_id, name in enumerate(topics):
        data += _message(b"A", struct.pack("<BH", 0, msg_id) + name.encode())
    rows = sorted(((row["timestamp"], msg_id, row) for msg_id, name in enumerate(topics) for row in topics[name]),
                  key=lambda r: (r[0], r[1]))
    names = list(topics)
    for _, msg_id, row in rows:
        data += _message(b"D", struct.pack("<H", msg_id) + _pack(FIELDS[names[msg_id]], row))
    path.write_bytes(data)
    return path
