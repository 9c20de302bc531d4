"""CANopen expedited SDO transfers (CiA 301 §7.2.4.3), both ends, on a bus we own (no ROS import).

Client requests go to COB-ID 0x600 + node, server responses come from 0x580 + node (CiA 301
predefined connection set, §7.3.5). Every frame is 8 bytes: command specifier, the multiplexer
(index u16 little-endian, subindex u8) and 4 data bytes (little-endian):

- upload (read) initiate request ``0x40``; response ``0x4F``/``0x4B``/``0x47``/``0x43`` for 1/2/3/4
  data bytes (scs 2, e = 1, s = 1, n = 4 − size in bits 2-3; §7.2.4.3.6);
- download (write) initiate request ``0x2F``/``0x2B``/``0x27``/``0x23`` (ccs 1, e, s, n);
  response ``0x60`` (§7.2.4.3.3);
- abort ``0x80`` with the abort code u32 (§7.2.4.3.17; meanings: CiA 301 Table 22).

The command-specifier constants, the multiplexer struct and the abort-code texts are canopen's
(``canopen.sdo.constants``, ``canopen.sdo.exceptions.SdoAbortedError.CODES``). canopen's own
``SdoClient`` is not used: it sends through ``Network.send_message`` and blocks on a queue that
only canopen's ``Network`` Notifier thread fills (``on_response``). On a bus the backend owns,
that Notifier would consume (steal) every frame the backend must read itself, and in the
in-process tests nothing would step the simulated firmware while the client blocks, so every
transfer would time out. Only expedited transfers (≤ 4 bytes) are needed here, so this module
encodes them itself; a segmented answer is reported as an error.
"""

from __future__ import annotations

import struct

from canopen.sdo.constants import (
    ABORT_TIMED_OUT,
    EXPEDITED,
    REQUEST_ABORTED,
    REQUEST_DOWNLOAD,
    REQUEST_UPLOAD,
    RESPONSE_ABORTED,
    RESPONSE_DOWNLOAD,
    RESPONSE_UPLOAD,
    SDO_STRUCT,
    SIZE_SPECIFIED,
)
from canopen.sdo.exceptions import SdoAbortedError

__all__ = [
    "ABORT_TIMED_OUT",
    "SDO_TYPES",
    "SdoError",
    "SdoReply",
    "abort_frame",
    "abort_meaning",
    "decode_request",
    "decode_response",
    "download_request",
    "download_response",
    "pack_value",
    "unpack_value",
    "upload_request",
    "upload_response",
]

SDO_TYPES: dict[str, tuple[str, int]] = {
    # CiA 301 basic data types: name -> (struct code, bytes)
    "u8": ("B", 1),
    "i8": ("b", 1),
    "u16": ("H", 2),
    "i16": ("h", 2),
    "u32": ("I", 4),
    "i32": ("i", 4),
}
_DATA = struct.Struct("<4s")
_ABORT = struct.Struct("<I")


def abort_meaning(code: int) -> str:
    """The CiA 301 text of SDO abort ``code`` (canopen's table), or "unknown abort code"."""
    return SdoAbortedError.CODES.get(code, "unknown abort code")


class SdoError(RuntimeError):
    """An SDO transfer failed: ``abort_code`` (None for a timeout/protocol error) and its
    CiA 301 ``meaning``; the message names the object (index:subindex) and what was done."""

    def __init__(
        self, what: str, index: int, subindex: int, abort_code: int | None = None, detail: str = ""
    ) -> None:
        self.index, self.subindex, self.abort_code = index, subindex, abort_code
        self.meaning = abort_meaning(abort_code) if abort_code is not None else detail
        code = (
            f"SDO abort 0x{abort_code:08X} ({self.meaning})"
            if abort_code is not None
            else self.meaning
        )
        super().__init__(f"{what} 0x{index:04X}:{subindex:02X}: {code}")


def pack_value(value: int, typ: str) -> bytes:
    """Little-endian bytes of ``value`` as CiA 301 type ``typ`` (struct.error: does not fit)."""
    code, _ = SDO_TYPES[typ]
    return struct.pack("<" + code, value)


def unpack_value(data: bytes, typ: str) -> int:
    """``typ`` value from the first bytes of ``data`` (little-endian)."""
    code, size = SDO_TYPES[typ]
    return int(struct.unpack_from("<" + code, data)[0]) if len(data) >= size else 0


def _frame(command: int, index: int, subindex: int, data: bytes = b"") -> bytes:
    return SDO_STRUCT.pack(command, index, subindex) + _DATA.pack(data)


# --------------------------------------------------------------------------- client side
def upload_request(index: int, subindex: int) -> bytes:
    """Upload (read) initiate request, CiA 301 §7.2.4.3.5."""
    return _frame(REQUEST_UPLOAD, index, subindex)


def download_request(index: int, subindex: int, data: bytes) -> bytes:
    """Expedited download (write) initiate request of 1-4 bytes, CiA 301 §7.2.4.3.2."""
    if not 1 <= len(data) <= 4:
        raise ValueError(f"expedited SDO carries 1-4 bytes, got {len(data)}")
    cmd = REQUEST_DOWNLOAD | EXPEDITED | SIZE_SPECIFIED | ((4 - len(data)) << 2)
    return _frame(cmd, index, subindex, data)


def abort_frame(index: int, subindex: int, code: int) -> bytes:
    """Abort transfer (either side), CiA 301 §7.2.4.3.17."""
    return SDO_STRUCT.pack(REQUEST_ABORTED, index, subindex) + _ABORT.pack(code)


class SdoReply:
    """A decoded server response: ``kind`` ("upload", "download", "abort"), the multiplexer,
    the data bytes (upload) or the abort code."""

    __slots__ = ("abort_code", "data", "index", "kind", "subindex")

    def __init__(
        self, kind: str, index: int, subindex: int, data: bytes = b"", abort_code: int = 0
    ) -> None:
        self.kind, self.index, self.subindex = kind, index, subindex
        self.data, self.abort_code = data, abort_code


def decode_response(frame: bytes) -> SdoReply:
    """Decode a server response (8 bytes); ValueError for anything but an expedited upload, a
    download confirmation or an abort."""
    if len(frame) != 8:
        raise ValueError(f"SDO frame of {len(frame)} bytes (CiA 301: 8)")
    cmd, index, subindex = SDO_STRUCT.unpack_from(frame)
    scs = cmd & 0xE0
    if scs == RESPONSE_ABORTED:
        return SdoReply("abort", index, subindex, abort_code=_ABORT.unpack_from(frame, 4)[0])
    if scs == RESPONSE_DOWNLOAD:
        return SdoReply("download", index, subindex)
    if scs == RESPONSE_UPLOAD:
        if not cmd & EXPEDITED:
            raise ValueError(
                f"segmented SDO upload of 0x{index:04X}:{subindex:02X} "
                f"(only expedited transfers are supported)"
            )
        n = 4 - ((cmd >> 2) & 0x3) if cmd & SIZE_SPECIFIED else 4
        return SdoReply("upload", index, subindex, data=bytes(frame[4 : 4 + n]))
    raise ValueError(f"unexpected SDO command specifier 0x{cmd:02X}")


# --------------------------------------------------------------------------- server side
def decode_request(frame: bytes) -> tuple[str, int, int, bytes]:
    """(kind, index, subindex, data) of a client request: kind "upload", "download" (data =
    the expedited bytes), "abort" or "unsupported" (segmented/block transfers)."""
    cmd, index, subindex = SDO_STRUCT.unpack_from(frame)
    ccs = cmd & 0xE0
    if ccs == REQUEST_UPLOAD:
        return "upload", index, subindex, b""
    if ccs == REQUEST_DOWNLOAD and cmd & EXPEDITED:
        n = 4 - ((cmd >> 2) & 0x3) if cmd & SIZE_SPECIFIED else 4
        return "download", index, subindex, bytes(frame[4 : 4 + n])
    if ccs == REQUEST_ABORTED:
        return "abort", index, subindex, b""
    return "unsupported", index, subindex, b""


def upload_response(index: int, subindex: int, data: bytes) -> bytes:
    """Expedited upload initiate response of 1-4 bytes, CiA 301 §7.2.4.3.6."""
    cmd = RESPONSE_UPLOAD | EXPEDITED | SIZE_SPECIFIED | ((4 - len(data)) << 2)
    return _frame(cmd, index, subindex, data)


def download_response(index: int, subindex: int) -> bytes:
    """Download initiate response (write confirmed), CiA 301 §7.2.4.3.3."""
    return _frame(RESPONSE_DOWNLOAD, index, subindex)
