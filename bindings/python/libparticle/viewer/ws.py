"""A small RFC 6455 websocket endpoint on the standard library: the handshake, and
reading and writing frames on a connected socket. Enough for one page per connection:
text and binary messages (fragmented ones are joined), ping/pong, close. Messages from
the page are limited to MAX_MESSAGE bytes (a larger one closes the connection)."""
import base64
import hashlib
import struct

GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"
MAX_MESSAGE = 1 << 16
TEXT, BINARY, CLOSE, PING, PONG = 0x1, 0x2, 0x8, 0x9, 0xA


class Closed(Exception):
    """The peer closed the connection (or broke the protocol)."""


def accept_key(key):
    """Sec-WebSocket-Accept for a Sec-WebSocket-Key (RFC 6455, section 4.2.2)."""
    return base64.b64encode(hashlib.sha1((key + GUID).encode("ascii")).digest()).decode()


def encode(opcode, payload):
    """One unmasked, unfragmented frame (server to client)."""
    n = len(payload)
    if n < 126:
        head = struct.pack("!BB", 0x80 | opcode, n)
    elif n < 1 << 16:
        head = struct.pack("!BBH", 0x80 | opcode, 126, n)
    else:
        head = struct.pack("!BBQ", 0x80 | opcode, 127, n)
    return head + payload


def _read_exact(rfile, n):
    data = rfile.read(n)
    if data is None or len(data) < n:
        raise Closed("connection closed")
    return data


def read_frame(rfile):
    """(fin, opcode, payload) of the next frame; client frames must be masked."""
    b0, b1 = _read_exact(rfile, 2)
    fin, opcode = bool(b0 & 0x80), b0 & 0x0F
    if b0 & 0x70:
        raise Closed("reserved bits set")
    if not b1 & 0x80:
        raise Closed("unmasked client frame")
    n = b1 & 0x7F
    if n == 126:
        n = struct.unpack("!H", _read_exact(rfile, 2))[0]
    elif n == 127:
        n = struct.unpack("!Q", _read_exact(rfile, 8))[0]
    if n > MAX_MESSAGE:
        raise Closed("message too large")
    mask = _read_exact(rfile, 4)
    data = bytearray(_read_exact(rfile, n))
    for i in range(n):
        data[i] ^= mask[i & 3]
    return fin, opcode, bytes(data)


def read_message(rfile, send):
    """(opcode, payload) of the next text or binary message, answering pings with
    `send(bytes)`; raises Closed at a close frame or a broken stream."""
    parts, first = [], None
    while True:
        fin, op, data = read_frame(rfile)
        if op == CLOSE:
            try:
                send(encode(CLOSE, data[:2]))
            except OSError:
                pass
            raise Closed("closed by the peer")
        if op == PING:
            send(encode(PONG, data))
            continue
        if op == PONG:
            continue
        if op in (TEXT, BINARY):
            if first is not None:
                raise Closed("a new message inside a fragmented one")
            first = op
        elif op != 0 or first is None:
            raise Closed("unexpected opcode %d" % op)
        parts.append(data)
        if sum(len(p) for p in parts) > MAX_MESSAGE:
            raise Closed("message too large")
        if fin:
            return first, b"".join(parts)
