"""Shared-secret authentication of a ``hilbench/1`` session: challenge and response.

The server answers a HELLO with ``CHALLENGE`` and a fresh random nonce (16 bytes,
32 hex digits); the client answers ``AUTH`` with HMAC-SHA256 of the nonce and the
protocol version under the shared secret; only then does the server open the
session (WELCOME). The secret never crosses the wire, and a captured response is
useless on another connection, whose nonce differs. The secret is read from a
file (``--auth-token-file``) or from the environment variable
``HIL_BENCH_AUTH_TOKEN``; see docs/security.md for what this does and does not
protect against (no encryption: tunnel a remote cell through SSH or a VPN).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

from hil_bench.errors import ConfigError

from .protocol import VERSION

__all__ = ["TOKEN_ENV", "load_token", "new_nonce", "response_for", "verify"]

TOKEN_ENV = "HIL_BENCH_AUTH_TOKEN"
_MIN_TOKEN_BYTES = 16


def load_token(path: str | Path | None = None) -> bytes | None:
    """The shared secret from ``path``, else from ``$HIL_BENCH_AUTH_TOKEN``, else None.

    Raises:
        ConfigError: the file cannot be read, or the secret is shorter than 16 bytes.
    """
    if path is not None:
        try:
            token = Path(path).read_bytes().strip()
        except OSError as exc:
            raise ConfigError(f"cannot read the auth token file {path}: {exc.strerror}") from None
        where = str(path)
    else:
        text = os.environ.get(TOKEN_ENV)
        if not text:
            return None
        token, where = text.strip().encode(), f"${TOKEN_ENV}"
    if len(token) < _MIN_TOKEN_BYTES:
        raise ConfigError(f"the auth token in {where} is shorter than {_MIN_TOKEN_BYTES} bytes")
    return token


def new_nonce() -> str:
    """A fresh challenge: 16 random bytes as 32 hex digits."""
    return secrets.token_hex(16)


def response_for(token: bytes, nonce: str) -> str:
    """The AUTH response to ``nonce``: HMAC-SHA256 over the nonce and the version, hex."""
    return hmac.new(token, f"{nonce} {VERSION}".encode("ascii"), hashlib.sha256).hexdigest()


def verify(token: bytes, nonce: str, response: str) -> bool:
    """Whether ``response`` answers ``nonce`` (compared in constant time)."""
    return hmac.compare_digest(response_for(token, nonce), response)
