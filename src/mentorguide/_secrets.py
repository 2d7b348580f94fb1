"""One scrubber for secrets in text that is about to be shown, logged or raised (SPEC §12).

Every message that quotes a reply, a request, a URL or an exception passes through
:func:`scrub`, which removes

- every secret value registered with :func:`register_secret` (the API key the LLM client
  read from the environment), wherever it appears, even inside other words;
- any ``Authorization`` / ``Proxy-Authorization`` value and any ``Bearer`` token;
- ``Basic`` credentials (base64 of ``user:password``);
- the user-info of a URL (``https://user:password@host`` → ``https://***@host``);
- OpenAI-style keys (``sk-…``) that a server echoes back, even when they are not ours.

Scrub *before* truncating: :func:`quote` does both in that order, so that a key cut in
half at the truncation point can never slip through as an unrecognisable fragment.
"""

from __future__ import annotations

import base64
import binascii
import re

__all__ = ["REDACTED", "quote", "register_secret", "scrub", "url_has_userinfo"]

REDACTED = "***"

_SECRETS: set[str] = set()

_AUTH_HEADER = re.compile(r"(?i)((?:proxy-)?authorization[\"']?\s*[:=]\s*[\"']?)([^\r\n\"']+)")
_BEARER = re.compile(r"(?i)\b(bearer\s+)[A-Za-z0-9._~+/=:-]+")
_BASIC = re.compile(r"\b(Basic\s+)([A-Za-z0-9+/]{4,}={0,2})")
_USERINFO = re.compile(r"(?i)\b([a-z][a-z0-9+.-]*://)[^\s/?#@\"'<>]+@")
_KEY_LIKE = re.compile(r"\bsk-[A-Za-z0-9_-]{6,}")

_QUOTE_WINDOW = 4096
"""How far past the quoted part :func:`quote` scrubs (no key is this long)."""


def register_secret(value: str | None) -> None:
    """Remember ``value`` (an API key) so that :func:`scrub` removes it everywhere."""
    if value and len(value) >= 4:
        _SECRETS.add(value)


def _basic(match: re.Match[str]) -> str:
    token = match.group(2)
    try:
        decoded = base64.b64decode(token + "=" * (-len(token) % 4), validate=True)
    except (binascii.Error, ValueError):
        return match.group(0)
    return match.group(1) + REDACTED if b":" in decoded else match.group(0)


def scrub(text: str, *secrets: str | None) -> str:
    """``text`` without any registered or given secret, auth value or URL user-info."""
    if not text:
        return text
    for secret in sorted({*_SECRETS, *(s for s in secrets if s and len(s) >= 4)}, key=len)[::-1]:
        if secret in text:
            text = text.replace(secret, REDACTED)
    text = _AUTH_HEADER.sub(lambda m: m.group(1) + REDACTED, text)
    text = _BEARER.sub(lambda m: m.group(1) + REDACTED, text)
    text = _BASIC.sub(_basic, text)
    text = _USERINFO.sub(lambda m: m.group(1) + REDACTED + "@", text)
    return _KEY_LIKE.sub("sk-" + REDACTED, text)


def quote(text: str, limit: int, *secrets: str | None) -> str:
    """The start of ``text``, scrubbed first and then cut to ``limit`` characters (``…``)."""
    clean = scrub(text[: limit + _QUOTE_WINDOW], *secrets)
    cut = len(clean) > limit or len(text) > limit + _QUOTE_WINDOW
    return clean[:limit] + "…" if cut else clean


def url_has_userinfo(url: str) -> bool:
    """Whether ``url`` carries ``user[:password]@`` before its host."""
    head = url.split("://", 1)
    if len(head) != 2:
        return False
    authority = re.split(r"[/?#]", head[1], maxsplit=1)[0]
    return "@" in authority
