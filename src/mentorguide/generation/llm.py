"""An async OpenAI-compatible chat-completions client on httpx, with the errors translated.

OpenAI, Ollama, vLLM and the llama.cpp server all speak ``POST {base_url}/chat/completions``;
this client talks to any of them. The API key comes from an environment variable and is
sent only in the ``Authorization`` header: it is never printed, never part of ``repr``,
an error message or the metadata: every message that quotes a reply, a URL or an
exception passes through :func:`mentorguide._secrets.scrub` (the key, any
``Authorization`` value, URL user-info), in case a server echoes them back. A base URL with
user-info (``http://user:pass@host/v1``) is refused, since httpx would send it as Basic
auth. A reply larger than ``max_reply_bytes`` (streamed or not) is not read further. Every request runs under a timeout; 429, 5xx, timeouts and connection errors are
retried a bounded number of times with exponential backoff that honours ``Retry-After``
(capped). A refused connection is retried at most once, after a tiny pause: nothing is
listening, and the caller's fallback should not wait for long backoffs. 401/403, 404,
other 4xx and malformed bodies are :class:`~mentorguide.errors.LLMResponseError`;
an unreachable or persistently failing endpoint is
:class:`~mentorguide.errors.LLMUnavailable`. httpx errors never leave this module
untranslated (``raise ... from exc``).
"""

from __future__ import annotations

import asyncio
import functools
import json
import os
import ssl
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any
from urllib.parse import urlsplit, urlunsplit

import httpx

from mentorguide._secrets import quote, register_secret, scrub, url_has_userinfo
from mentorguide.errors import GenerationError, LLMResponseError, LLMUnavailable
from mentorguide.protocols import ChatMessage

__all__ = [
    "DEFAULT_BASE_URL",
    "DEFAULT_MAX_REPLY_BYTES",
    "DEFAULT_MODEL",
    "OpenAIChatClient",
    "ScriptedChatClient",
    "public_url",
]

DEFAULT_BASE_URL = "https://api.openai.com/v1"
DEFAULT_MODEL = "gpt-4o"
DEFAULT_MAX_REPLY_BYTES = 4 * 1024 * 1024
"""The largest reply read (4 MiB): a scenario file is at most 1 MB (SPEC §2)."""

_RETRY_STATUS = frozenset({408, 409, 425, 429, 500, 502, 503, 504})
_REFUSED_RETRIES = 1
_REFUSED_BACKOFF = 0.01


def public_url(url: str) -> str:
    """``url`` without user name, password, query or fragment (safe to log and store)."""
    parts = urlsplit(url)
    host = parts.hostname or ""
    if ":" in host:
        host = f"[{host}]"
    netloc = host + (f":{parts.port}" if parts.port is not None else "")
    return urlunsplit((parts.scheme, netloc, parts.path.rstrip("/"), "", ""))


class OpenAIChatClient:
    """A :class:`~mentorguide.protocols.ChatClient` for any OpenAI-compatible endpoint.

    Use it as an async context manager (``async with OpenAIChatClient(...) as llm``) or
    call :meth:`aclose`. ``base_url`` is the API root (``http://127.0.0.1:11434/v1`` for
    Ollama, ``http://127.0.0.1:8080/v1`` for llama.cpp). The key is read from
    ``api_key_env`` when the client is built; with no key set, no ``Authorization`` header
    is sent (local servers need none).

    ``timeout`` bounds each attempt (connect, read, write); ``max_retries`` is the number
    of extra attempts after a retryable failure; the n-th retry waits
    ``backoff * 2**(n-1)`` seconds, or the server's ``Retry-After`` when it is larger, both
    capped at ``max_backoff``. With ``stream=True`` the reply is read as server-sent events
    and each piece is passed to ``on_delta``. A reply body over ``max_reply_bytes`` is an
    :class:`~mentorguide.errors.LLMResponseError` (reading stops there).
    """

    def __init__(
        self,
        base_url: str = DEFAULT_BASE_URL,
        model: str = DEFAULT_MODEL,
        *,
        api_key_env: str = "OPENAI_API_KEY",
        timeout: float = 60.0,
        max_retries: int = 3,
        backoff: float = 0.5,
        max_backoff: float = 20.0,
        stream: bool = False,
        on_delta: Callable[[str], None] | None = None,
        transport: httpx.AsyncBaseTransport | None = None,
        max_reply_bytes: int = DEFAULT_MAX_REPLY_BYTES,
    ) -> None:
        if url_has_userinfo(base_url):
            raise GenerationError(
                f"base URL {public_url(base_url)}: a user name or password in the URL "
                f"(user:pass@host) is refused: it would be sent as Basic auth instead of the "
                f"API key, and could end up in logs. Give the URL without it and put the key "
                f"in the environment variable {api_key_env}"
            )
        if timeout <= 0:
            raise ValueError(f"OpenAIChatClient: timeout must be > 0 seconds (got {timeout})")
        if max_retries < 0:
            raise ValueError(f"OpenAIChatClient: max_retries must be >= 0 (got {max_retries})")
        if max_reply_bytes <= 0:
            raise ValueError(
                f"OpenAIChatClient: max_reply_bytes must be > 0 (got {max_reply_bytes})"
            )
        self.base_url = base_url.rstrip("/")
        self.model = model
        self.api_key_env = api_key_env
        self.timeout = timeout
        self.max_retries = max_retries
        self.backoff = backoff
        self.max_backoff = max_backoff
        self.stream = stream
        self.on_delta = on_delta
        self.max_reply_bytes = max_reply_bytes
        self.requests_sent = 0
        self._key = os.environ.get(api_key_env) or None
        register_secret(self._key)
        self._transport = transport
        self._http: httpx.AsyncClient | None = None

    # ------------------------------------------------------------------ lifecycle

    def __repr__(self) -> str:
        key = "set" if self._key else "not set"
        return (
            f"OpenAIChatClient(base_url={public_url(self.base_url)!r}, model={self.model!r}, "
            f"api_key_env={self.api_key_env!r} ({key}))"
        )

    @property
    def public_base_url(self) -> str:
        """The base URL without credentials, for logs and metadata."""
        return public_url(self.base_url)

    @property
    def endpoint(self) -> str:
        return f"{self.base_url}/chat/completions"

    async def __aenter__(self) -> OpenAIChatClient:
        self._client()
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        if self._http is not None:
            await self._http.aclose()
            self._http = None

    def _client(self) -> httpx.AsyncClient:
        if self._http is None:
            # Building an SSL context costs ~50 ms; plain-http endpoints (local servers)
            # need none, https ones share one per process. Redirects are not followed, so
            # an http endpoint can never lead to an unverified https request.
            https = self.base_url.lower().startswith("https:")
            self._http = httpx.AsyncClient(
                timeout=httpx.Timeout(self.timeout),
                transport=self._transport,
                trust_env=False,
                follow_redirects=False,
                verify=_ssl_context() if https else False,
            )
        return self._http

    # ------------------------------------------------------------------ requests

    async def complete(self, messages: Sequence[ChatMessage], *, temperature: float = 0.7) -> str:
        """Send one chat-completions request and return the assistant's text."""
        body: dict[str, Any] = {
            "model": self.model,
            "messages": [{"role": m.role, "content": m.content} for m in messages],
            "temperature": temperature,
        }
        if self.stream:
            body["stream"] = True
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._key:
            headers["Authorization"] = f"Bearer {self._key}"
        refused = 0
        attempt = 0
        while True:
            attempt += 1
            try:
                return await self._attempt(body, headers)
            except _Retryable as failure:
                retries_left = self.max_retries - (attempt - 1)
                if failure.refused:
                    refused += 1
                    retries_left = min(retries_left, _REFUSED_RETRIES - (refused - 1))
                if retries_left <= 0:
                    raise LLMUnavailable(
                        self._scrub(
                            f"LLM endpoint {self.public_base_url}: {failure.what} after "
                            f"{attempt} attempt(s); check that the server runs and --base-url "
                            f"is right, or generate offline (--llm offline)"
                        )
                    ) from failure.__cause__
                await asyncio.sleep(self._delay(attempt, failure))

    def _delay(self, attempt: int, failure: _Retryable) -> float:
        if failure.refused:
            return min(_REFUSED_BACKOFF, self.backoff)
        wait = float(self.backoff * 2.0 ** (attempt - 1))
        if failure.retry_after is not None:
            wait = max(wait, failure.retry_after)
        return max(0.0, min(wait, self.max_backoff))

    async def _attempt(self, body: dict[str, Any], headers: dict[str, str]) -> str:
        client = self._client()
        self.requests_sent += 1
        try:
            async with asyncio.timeout(self.timeout * 2 if self.stream else self.timeout + 1.0):
                async with client.stream(
                    "POST", self.endpoint, json=body, headers=headers
                ) as response:
                    if response.status_code != 200:
                        self._check_status(response, await self._read_capped(response))
                    if self.stream:
                        return await self._read_stream(response)
                    return self._content(await self._read_capped(response))
        except httpx.ConnectError as exc:
            raise _Retryable("connection failed", refused=_is_refused(exc)) from exc
        except (httpx.TimeoutException, TimeoutError) as exc:
            raise _Retryable(f"no answer within {self.timeout:g} s") from exc
        except (httpx.RemoteProtocolError, httpx.ReadError, httpx.WriteError) as exc:
            raise _Retryable(f"connection broken ({type(exc).__name__})") from exc
        except httpx.HTTPError as exc:
            raise LLMUnavailable(
                self._scrub(f"LLM endpoint {self.public_base_url}: request failed: {exc}")
            ) from exc

    def _too_big(self) -> LLMResponseError:
        return LLMResponseError(
            f"LLM endpoint {self.public_base_url}: the reply is larger than "
            f"{self.max_reply_bytes} bytes, reading stopped there (max_reply_bytes); a "
            f"scenario is at most 1 MB, so check --base-url and the server"
        )

    async def _read_capped(self, response: httpx.Response) -> bytes:
        """The body, read chunk by chunk, refused once it exceeds ``max_reply_bytes``."""
        declared = response.headers.get("content-length", "")
        if declared.isdigit() and int(declared) > self.max_reply_bytes:
            raise self._too_big()
        parts: list[bytes] = []
        total = 0
        async for chunk in response.aiter_bytes():
            total += len(chunk)
            if total > self.max_reply_bytes:
                raise self._too_big()
            parts.append(chunk)
        return b"".join(parts)

    def _check_status(self, response: httpx.Response, raw: bytes) -> None:
        status = response.status_code
        if status == 200:
            return
        where = f"LLM endpoint {self.public_base_url}"
        detail = _error_detail(raw, self._key)
        if status in _RETRY_STATUS:
            raise _Retryable(f"HTTP {status} {detail}".rstrip(), retry_after=_retry_after(response))
        if status in (401, 403):
            raise LLMResponseError(
                self._scrub(
                    f"{where}: HTTP {status} (not authorised) {detail}; set a valid API key in "
                    f"the environment variable {self.api_key_env} (it is never printed)"
                )
            )
        if status == 404:
            raise LLMResponseError(
                self._scrub(
                    f"{where}: HTTP 404 for {public_url(self.endpoint)} with model "
                    f"{self.model!r} {detail}; check --base-url (it usually ends in /v1) and "
                    f"--model"
                )
            )
        if 500 <= status < 600:
            raise _Retryable(f"HTTP {status} {detail}".rstrip())
        raise LLMResponseError(
            self._scrub(f"{where}: HTTP {status} {detail}; the request was refused")
        )

    def _content(self, raw: bytes) -> str:
        where = f"LLM endpoint {self.public_base_url}"
        try:
            data = json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
            start = quote(raw.decode("utf-8", "replace"), 60, self._key)
            raise LLMResponseError(
                f"{where}: the reply is not JSON (starts with {start!r}); "
                f"is --base-url an OpenAI-compatible API?"
            ) from exc
        try:
            content: object = data["choices"][0]["message"]["content"]
        except (KeyError, IndexError, TypeError) as exc:
            found = sorted(data)[:20] if isinstance(data, dict) else type(data).__name__
            raise LLMResponseError(
                self._scrub(
                    f"{where}: expected choices[0].message.content in the reply, found keys {found}"
                )
            ) from exc
        if not isinstance(content, str) or not content.strip():
            raise LLMResponseError(f"{where}: the reply's message content is empty")
        return content

    async def _read_stream(self, response: httpx.Response) -> str:
        pieces: list[str] = []
        total = 0
        buffer = b""
        async for chunk in response.aiter_bytes():
            total += len(chunk)
            if total > self.max_reply_bytes:
                raise self._too_big()
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                if self._stream_line(line, pieces):
                    return self._streamed_text(pieces)
        if buffer:
            self._stream_line(buffer, pieces)
        return self._streamed_text(pieces)

    def _stream_line(self, raw: bytes, pieces: list[str]) -> bool:
        """Take one server-sent-event line; ``True`` at ``[DONE]``."""
        line = raw.decode("utf-8", "replace").strip()
        if not line.startswith("data:"):
            return False
        payload = line[5:].strip()
        if payload == "[DONE]":
            return True
        try:
            delta = json.loads(payload)["choices"][0].get("delta", {}).get("content") or ""
        except (
            json.JSONDecodeError,
            KeyError,
            IndexError,
            TypeError,
            AttributeError,
            RecursionError,
        ):
            raise LLMResponseError(
                f"LLM endpoint {self.public_base_url}: a streamed event is not a "
                f"chat-completions chunk: {quote(payload, 60, self._key)!r}"
            ) from None
        if delta:
            pieces.append(delta)
            if self.on_delta is not None:
                self.on_delta(delta)
        return False

    def _streamed_text(self, pieces: list[str]) -> str:
        where = f"LLM endpoint {self.public_base_url}"
        text = "".join(pieces)
        if not text.strip():
            raise LLMResponseError(f"{where}: the streamed reply is empty")
        return text

    def _scrub(self, text: str) -> str:
        return scrub(text, self._key)


@functools.cache
def _ssl_context() -> ssl.SSLContext:
    import certifi

    return ssl.create_default_context(cafile=certifi.where())


class _Retryable(Exception):
    def __init__(
        self, what: str, *, retry_after: float | None = None, refused: bool = False
    ) -> None:
        super().__init__(what)
        self.what = what
        self.retry_after = retry_after
        self.refused = refused


def _is_refused(exc: BaseException) -> bool:
    seen: BaseException | None = exc
    for _ in range(6):
        if seen is None:
            break
        if isinstance(seen, ConnectionRefusedError):
            return True
        if "refused" in str(seen).lower() or "errno 111" in str(seen).lower():
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _retry_after(response: httpx.Response) -> float | None:
    value = response.headers.get("retry-after")
    if value is None:
        return None
    try:
        seconds = float(value)
    except ValueError:
        return None  # an HTTP date: use our own backoff
    return seconds if seconds >= 0 else None


def _error_detail(raw: bytes, key: str | None) -> str:
    """The server's complaint, scrubbed, then shortened (in that order)."""
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError, ValueError, RecursionError):
        text = raw.decode("utf-8", "replace").strip()
        return f"({quote(text, 120, key)})" if text else ""
    if isinstance(data, dict):
        err = data.get("error")
        if isinstance(err, dict) and isinstance(err.get("message"), str):
            return f"({quote(err['message'], 200, key)})"
        if isinstance(err, str):
            return f"({quote(err, 200, key)})"
    return ""


class ScriptedChatClient:
    """A test double: answers from a list of replies (or a function of the messages).

    Records every request in :attr:`requests`. A reply that is an exception instance is
    raised instead of returned, to script failures.
    """

    def __init__(
        self,
        replies: Sequence[str | BaseException] | Callable[[Sequence[ChatMessage]], str],
        *,
        model: str = "scripted",
    ) -> None:
        self._replies = replies
        self.model = model
        self.public_base_url: str | None = None
        self.requests: list[list[ChatMessage]] = []

    async def complete(self, messages: Sequence[ChatMessage], *, temperature: float = 0.7) -> str:
        self.requests.append(list(messages))
        if callable(self._replies):
            return self._replies(messages)
        index = len(self.requests) - 1
        if index >= len(self._replies):
            raise LLMResponseError(
                f"ScriptedChatClient: request {index + 1} but only {len(self._replies)} replies scripted"
            )
        reply = self._replies[index]
        if isinstance(reply, BaseException):
            raise reply
        return reply
