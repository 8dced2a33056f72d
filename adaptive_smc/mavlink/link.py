"""One MAVLink 2 link: open/close/reopen, thread-safe send, filtered receive, signing, counters.

Connection URLs are pymavlink's (``mavutil.mavlink_connection``):

* ``udpin:HOST:PORT`` — listen (e.g. ``udpin:0.0.0.0:14540``, where PX4 SITL's offboard link
  sends); replies go to the peers heard from;
* ``udpout:HOST:PORT`` — send to ``HOST:PORT`` first (the peer learns our address);
* ``tcp:HOST:PORT`` — TCP client (ArduPilot SITL serves ``tcp:127.0.0.1:5760``);
* ``tcpin:HOST:PORT`` — TCP server (used by the simulated vehicle);
* a serial device path (``/dev/ttyUSB0``, ``/dev/serial/by-id/...``) with a baud rate.

Receiving: bytes that do not parse (bad CRC, bad prefix, truncated frames), messages from a
system other than the accepted one and — with signing on — unsigned or wrongly signed messages
are dropped and counted in :class:`LinkCounters`; they never reach the caller.

Signing (MAVLink 2, https://mavlink.io/en/guide/message_signing.html): a 32-byte secret key;
every outgoing frame carries link id, a 48-bit timestamp (10 µs units since 2015-01-01 UTC) and
the first 6 bytes of SHA-256(key ‖ frame). The timestamp must never go backwards on a link, so
a reopened link starts at ``max(now, last used + 1)``. The key is never logged or printed.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import select
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")  # pymavlink picks the wire protocol from this at import
from pymavlink import mavutil

_STREAM_PREFIXES = ("tcp:", "tcpin:")
_NETWORK_PREFIXES = ("udpin:", "udpout:", "udp:", *_STREAM_PREFIXES)
SIGNING_EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01T00:00:00Z, the epoch of MAVLink 2 signing timestamps."""
MAVLINK_MSG_ID_RADIO_STATUS = 109
"""The one message the signing spec lets through unsigned (radios cannot sign)."""


class LinkError(ValueError):
    """A link parameter is unusable; the message names it and says what is allowed."""


def validate_url(url: str, name: str = "connection.url") -> str:
    """``url`` if it is one of the supported forms; :class:`LinkError` naming ``name`` if not."""
    if url.startswith(_NETWORK_PREFIXES):
        host, _, port = url.split(":", 1)[1].rpartition(":")
        if host and port.isdigit() and 0 < int(port) < 65536:
            return url
        raise LinkError(f"{name} {url!r}: expected PREFIX:HOST:PORT with PORT in 1…65535")
    if url.startswith("/dev/") or url.upper().startswith("COM"):
        return url
    raise LinkError(f"{name} {url!r}: allowed forms are udpin:HOST:PORT, udpout:HOST:PORT, "
                    "tcp:HOST:PORT, tcpin:HOST:PORT or a serial device (/dev/...)")


def signing_key(text: str, name: str = "signing.key") -> bytes:
    """The 32-byte key from 64 hex digits, or SHA-256 of any other non-empty passphrase (how
    MAVProxy's ``signing setup`` and QGroundControl derive a key from a passphrase)."""
    text = text.strip()
    if not text:
        raise LinkError(f"{name} is empty")
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode()).digest()


def signing_key_from_file(path: str, name: str = "signing.key_file") -> bytes:
    """The key in ``path`` (32 raw bytes, or text as for :func:`signing_key`)."""
    try:
        data = Path(path).expanduser().read_bytes()
    except OSError as exc:
        raise LinkError(f"{name}: cannot read the key file ({exc.strerror})") from None
    if len(data) == 32:
        return data
    try:
        return signing_key(data.decode(), name)
    except UnicodeDecodeError:
        raise LinkError(f"{name}: not 32 raw bytes and not text") from None


def signing_timestamp_now() -> int:
    """Current MAVLink 2 signing timestamp (10 µs units since 2015-01-01 UTC)."""
    return int((max(time.time(), SIGNING_EPOCH_UNIX_S) - SIGNING_EPOCH_UNIX_S) * 100_000)


@dataclass(frozen=True)
class SigningConfig:
    """MAVLink 2 signing of one link.

    Attributes:
        key: 32-byte secret (``repr`` hides it).
        link_id: this link's id in the signature (0…255).
        allow_unsigned: accept unsigned incoming messages (signed ones are still checked).
    """

    key: bytes = field(repr=False)
    link_id: int = 0
    allow_unsigned: bool = False

    def __post_init__(self) -> None:
        if len(self.key) != 32:
            raise LinkError("signing key must be 32 bytes")
        if not 0 <= self.link_id <= 255:
            raise LinkError(f"signing.link_id {self.link_id} is out of range; allowed: 0…255")


@dataclass
class LinkCounters:
    """What the link received and dropped, since it was created (all reopenings)."""

    accepted: int = 0
    sent: int = 0
    bad_data: int = 0
    signature_rejected: int = 0
    other_system: int = 0
    reopened: int = 0


class _SignatureCheck:
    """Incoming-signature check that verifies the hash *before* it records the timestamp.

    pymavlink 2.4's ``MAVLink.check_signature`` stores a frame's timestamp for its stream
    (link id, system, component) before comparing the signature, so one forged frame with a
    timestamp in the future makes every genuine frame after it "old" and rejected. The spec's
    order (https://mavlink.io/en/guide/message_signing.html, "Accepting Signed Packets") is:
    signature first, then the timestamp rules; only an accepted frame advances the stream.
    """

    NEW_STREAM_WINDOW = 6_000_000
    """A new stream is accepted up to one minute (in 10 µs units) behind our timestamp."""

    def __init__(self, mav) -> None:
        self._mav = mav

    def __call__(self, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        signing = self._mav.signing
        digest = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if digest != bytes(msgbuf[-6:]):
            return False
        timestamp = int.from_bytes(msgbuf[-12:-6], "little")
        stream = (msgbuf[-13], src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if last is not None and timestamp <= last:
            return False
        if last is None and timestamp + self.NEW_STREAM_WINDOW < signing.timestamp:
            return False
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True


def _drop_tcp_client(conn) -> None:
    """A ``tcpin:`` connection whose client sent EOF: close it and listen again (pymavlink's
    ``mavtcpin`` only does so on a socket error, not on an orderly close)."""
    with contextlib.suppress(OSError):
        conn.port.close()
    conn.port = None
    conn.fd = conn.listen.fileno()
    _drop_partial_frame(conn.mav)


def _drop_partial_frame(mav) -> None:
    """Empty pymavlink's parser buffer. A datagram carries whole frames, so bytes left at its
    end are garbage; kept, they would swallow the start of the next datagram's good frame (the
    parser consumes a bad frame's whole declared length)."""
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavutil.mavlink.HEADER_LEN_V1 + 2
    mav.have_prefix_error = False


class MavlinkLink:
    """A MAVLink 2 link owned by one receiving thread; :meth:`send` may be called from any.

    Args:
        url: connection URL (:func:`validate_url`).
        source_system, source_component: our ids in every frame we send.
        baud: serial baud rate (ignored for network URLs).
        signing: sign outgoing frames and check incoming ones; None = off.
    """

    def __init__(self, url: str, source_system: int, source_component: int,
                 baud: int = 921600, signing: SigningConfig | None = None) -> None:
        self.url = validate_url(url)
        self.source_system = source_system
        self.source_component = source_component
        self.baud = baud
        self.signing = signing
        self.accept_system: int | None = None
        """Only messages from this system id are delivered (None: any)."""
        self.counters = LinkCounters()
        self._conn = None
        self._send_lock = threading.Lock()
        self._last_timestamp = 0

    @property
    def is_open(self) -> bool:
        """Whether the link currently has an open connection."""
        return self._conn is not None

    @property
    def is_stream(self) -> bool:
        """TCP links end when the peer goes; datagram and serial links do not."""
        return self.url.startswith(_STREAM_PREFIXES)

    def open(self) -> None:
        """Open (or reopen) the connection. Raises OSError when it cannot be opened."""
        self.close()
        kwargs = {"source_system": self.source_system, "source_component": self.source_component}
        if self.url.startswith("tcp:"):  # one attempt; reconnecting is the caller's back-off
            kwargs.update(retries=0, autoreconnect=False)
        elif not self.url.startswith(_NETWORK_PREFIXES):
            kwargs["baud"] = self.baud
        conn = mavutil.mavlink_connection(self.url, **kwargs)
        conn.mav.robust_parsing = True
        if self.signing is not None:
            self._last_timestamp = max(signing_timestamp_now(), self._last_timestamp + 1)
            allow = self.signing.allow_unsigned
            conn.setup_signing(
                self.signing.key, sign_outgoing=True, link_id=self.signing.link_id,
                initial_timestamp=self._last_timestamp,
                allow_unsigned_callback=lambda _mav, msg_id: allow
                or msg_id == MAVLINK_MSG_ID_RADIO_STATUS)
            conn.mav.check_signature = _SignatureCheck(conn.mav)
        with self._send_lock:
            self._conn = conn

    def close(self) -> None:
        """Close the connection (idempotent)."""
        with self._send_lock:
            conn, self._conn = self._conn, None
            if conn is not None and self.signing is not None:
                self._last_timestamp = max(self._last_timestamp, conn.mav.signing.timestamp)
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.close()

    def reopen(self) -> None:
        """Close and open again (counted). Raises OSError when it cannot be opened."""
        self.counters.reopened += 1
        self.open()

    def send(self, msg) -> bool:
        """Send one pymavlink message object; False if the link is closed or the write failed."""
        with self._send_lock:
            if self._conn is None:
                return False
            try:
                self._conn.mav.send(msg)
            except OSError:
                return False
            self.counters.sent += 1
            return True

    @property
    def mav(self):
        """The pymavlink ``MAVLink`` encoder (for ``*_encode`` message constructors)."""
        if self._conn is None:
            raise ConnectionError("link is closed")
        return self._conn.mav

    def receive(self, timeout_s: float) -> list:
        """Messages that arrived within ``timeout_s`` [s], after filtering (see the module
        docstring). Raises ConnectionError when a stream link was closed by the peer."""
        conn = self._conn
        if conn is None:
            time.sleep(timeout_s)
            return []
        try:
            ready, _, _ = select.select([conn.fd], [], [], timeout_s)
        except (OSError, ValueError):
            raise ConnectionError("link descriptor closed") from None
        if not ready:
            return []
        server = self.url.startswith("tcpin:")
        accepting = server and conn.port is None  # readable listen socket: a client arrives
        try:
            data = conn.recv(65535)
        except OSError as exc:
            raise ConnectionError(f"receive failed: {exc}") from None
        if not data:
            if server:  # a server outlives its clients: listen again after an EOF
                if not accepting:
                    _drop_tcp_client(conn)
                return []
            if self.is_stream:
                raise ConnectionError("peer closed the connection")
            return []
        messages = conn.mav.parse_buffer(bytearray(data)) or []
        if not self.is_stream and conn.mav.buf_len() > 0:
            _drop_partial_frame(conn.mav)
            self.counters.bad_data += 1
        return self._accept(messages)

    def _accept(self, messages: list) -> list:
        out = []
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")).lower():
                    self.counters.signature_rejected += 1
                else:
                    self.counters.bad_data += 1
            elif self.accept_system is not None and msg.get_srcSystem() != self.accept_system:
                self.counters.other_system += 1
            else:
                self.counters.accepted += 1
                out.append(msg)
        return out
