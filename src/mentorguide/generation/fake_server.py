"""A real local HTTP server that speaks chat completions with scripted replies (a test double).

:class:`FakeChatServer` listens on ``127.0.0.1`` (port 0: the OS picks a free one) in a
background thread, answers ``POST /v1/chat/completions`` from a script of
:class:`FakeReply` values (an answer, an HTTP error with headers, a malformed body, a
hang, a streamed answer), and records every request it received (path, headers, JSON
body) so tests can assert what the client sent. Tests and examples use it to exercise
the real client over a real socket, with no network beyond the loopback interface.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from types import TracebackType
from typing import Any

__all__ = ["FakeChatServer", "FakeReply", "RecordedRequest"]


@dataclass(frozen=True)
class FakeReply:
    """One scripted answer. Build them with the class methods."""

    status: int = 200
    body: bytes = b""
    headers: tuple[tuple[str, str], ...] = (("Content-Type", "application/json"),)
    hang: float = 0.0
    chunks: tuple[bytes, ...] = ()

    @classmethod
    def answer(cls, content: str, *, model: str = "fake") -> FakeReply:
        """A normal chat-completions answer with ``content``."""
        data = {
            "id": "chatcmpl-fake",
            "object": "chat.completion",
            "model": model,
            "choices": [
                {
                    "index": 0,
                    "message": {"role": "assistant", "content": content},
                    "finish_reason": "stop",
                }
            ],
        }
        return cls(body=json.dumps(data).encode("utf-8"))

    @classmethod
    def error(
        cls, status: int, message: str = "error", *, headers: Sequence[tuple[str, str]] = ()
    ) -> FakeReply:
        """An HTTP error with an OpenAI-style error body and extra headers (``Retry-After``)."""
        body = json.dumps({"error": {"message": message, "type": "fake"}}).encode("utf-8")
        return cls(
            status=status,
            body=body,
            headers=(("Content-Type", "application/json"), *tuple(headers)),
        )

    @classmethod
    def raw(
        cls, body: str, *, status: int = 200, content_type: str = "application/json"
    ) -> FakeReply:
        """Any body at all (malformed JSON, HTML from a proxy, ...)."""
        return cls(
            status=status, body=body.encode("utf-8"), headers=(("Content-Type", content_type),)
        )

    @classmethod
    def hanging(cls, seconds: float) -> FakeReply:
        """Accept the request and say nothing for ``seconds`` (then answer 200 with no body)."""
        return cls(hang=seconds, body=b"{}")

    @classmethod
    def streamed(cls, pieces: Sequence[str]) -> FakeReply:
        """A ``stream: true`` answer: one server-sent event per piece, then ``[DONE]``."""
        events = [
            b"data: "
            + json.dumps({"choices": [{"index": 0, "delta": {"content": p}}]}).encode()
            + b"\n\n"
            for p in pieces
        ]
        return cls(
            headers=(("Content-Type", "text/event-stream"),),
            chunks=(*events, b"data: [DONE]\n\n"),
        )


@dataclass(frozen=True)
class RecordedRequest:
    """What the server received."""

    path: str
    headers: dict[str, str]
    body: dict[str, Any]

    @property
    def messages(self) -> list[dict[str, str]]:
        msgs = self.body.get("messages", [])
        return msgs if isinstance(msgs, list) else []

    @property
    def text(self) -> str:
        """All message contents, joined (for "does the request mention X" checks)."""
        return "\n".join(str(m.get("content", "")) for m in self.messages)


Script = Sequence[FakeReply] | Callable[[RecordedRequest, int], FakeReply]


@dataclass
class _State:
    script: Script
    requests: list[RecordedRequest] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)
    closing: threading.Event = field(default_factory=threading.Event)

    def next_reply(self, request: RecordedRequest) -> FakeReply:
        with self.lock:
            self.requests.append(request)
            index = len(self.requests) - 1
        if callable(self.script):
            return self.script(request, index)
        if index < len(self.script):
            return self.script[index]
        return FakeReply.error(500, f"fake server: no reply scripted for request {index + 1}")


class FakeChatServer:
    """A scripted chat-completions server on 127.0.0.1; use it as a (sync) context manager.

    ``script`` is a list of replies in request order, or a function
    ``(request, index) -> FakeReply``. ``base_url`` is ready for
    :class:`~mentorguide.generation.llm.OpenAIChatClient`.
    """

    def __init__(self, script: Script) -> None:
        self._state = _State(script)
        state = self._state

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, format: str, *args: Any) -> None:  # quiet
                return

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length", "0") or 0)
                raw = self.rfile.read(length) if length else b""
                try:
                    body = json.loads(raw.decode("utf-8")) if raw else {}
                except ValueError:
                    body = {"_raw": raw.decode("utf-8", "replace")}
                request = RecordedRequest(
                    path=self.path,
                    headers={k.lower(): v for k, v in self.headers.items()},
                    body=body if isinstance(body, dict) else {"_raw": body},
                )
                if self.path.rstrip("/") != "/v1/chat/completions":
                    reply = FakeReply.error(404, f"no route {self.path}")
                    with state.lock:
                        state.requests.append(request)
                else:
                    reply = state.next_reply(request)
                if reply.hang > 0:
                    state.closing.wait(reply.hang)
                    if state.closing.is_set():
                        self.close_connection = True
                        return
                self.send_response(reply.status)
                for key, value in reply.headers:
                    self.send_header(key, value)
                if reply.chunks:
                    self.send_header("Connection", "close")
                    self.end_headers()
                    for chunk in reply.chunks:
                        self.wfile.write(chunk)
                        self.wfile.flush()
                    self.close_connection = True
                    return
                self.send_header("Content-Length", str(len(reply.body)))
                self.end_headers()
                self.wfile.write(reply.body)

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        self._thread = threading.Thread(
            target=self._server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )

    @property
    def port(self) -> int:
        return int(self._server.server_address[1])

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    @property
    def requests(self) -> list[RecordedRequest]:
        with self._state.lock:
            return list(self._state.requests)

    def start(self) -> FakeChatServer:
        self._thread.start()
        return self

    def close(self) -> None:
        self._state.closing.set()
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def __enter__(self) -> FakeChatServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
