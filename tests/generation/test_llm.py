"""The OpenAI-compatible client against a real local HTTP server (and MockTransport for edges)."""

from __future__ import annotations

import socket
import time
from collections.abc import AsyncIterator, Iterator

import httpx
import pytest

from mentorguide.errors import GenerationError, LLMResponseError, LLMUnavailable
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.generation.llm import OpenAIChatClient, public_url
from mentorguide.protocols import ChatClient, ChatMessage

KEY = "sk-test-SECRET-0123456789"
MESSAGES = [ChatMessage("system", "You are a guide."), ChatMessage("user", "Say hello.")]


@pytest.fixture
def key_env(monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    monkeypatch.setenv("MG_TEST_KEY", KEY)
    yield "MG_TEST_KEY"


def _client(server: FakeChatServer, env: str, **kw: object) -> OpenAIChatClient:
    options: dict[str, object] = {"timeout": 2.0, "max_retries": 2, "backoff": 0.01}
    options.update(kw)
    return OpenAIChatClient(server.base_url, "test-model", api_key_env=env, **options)  # type: ignore[arg-type]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def test_good_answer_and_request_shape(key_env: str) -> None:
    with FakeChatServer([FakeReply.answer("Hello, visitors!")]) as server:
        async with _client(server, key_env) as llm:
            assert isinstance(llm, ChatClient)
            text = await llm.complete(MESSAGES, temperature=0.2)
    assert text == "Hello, visitors!"
    (req,) = server.requests
    assert req.path == "/v1/chat/completions"
    assert req.headers["authorization"] == f"Bearer {KEY}"
    assert req.body["model"] == "test-model"
    assert req.body["temperature"] == 0.2
    assert req.messages == [
        {"role": "system", "content": "You are a guide."},
        {"role": "user", "content": "Say hello."},
    ]


async def test_no_key_no_authorization_header(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MG_NO_KEY", raising=False)
    with FakeChatServer([FakeReply.answer("ok")]) as server:
        async with _client(server, "MG_NO_KEY") as llm:
            assert await llm.complete(MESSAGES) == "ok"
    assert "authorization" not in server.requests[0].headers


async def test_key_never_in_repr_or_errors(key_env: str) -> None:
    # a server that echoes the key back in its error body must not leak it either
    replies = [FakeReply.error(401, f"invalid key {KEY}")]
    with FakeChatServer(replies) as server:
        llm = _client(server, key_env)
        assert KEY not in repr(llm) and "set" in repr(llm)
        with pytest.raises(LLMResponseError) as info:
            await llm.complete(MESSAGES)
        await llm.aclose()
    message = str(info.value)
    assert "401" in message and key_env in message and KEY not in message
    assert len(server.requests) == 1  # 401 is not retried


async def test_429_honours_retry_after(key_env: str) -> None:
    replies = [
        FakeReply.error(429, "slow down", headers=[("Retry-After", "1")]),
        FakeReply.answer("ok"),
    ]
    with FakeChatServer(replies) as server:
        async with _client(server, key_env, backoff=0.01, max_backoff=5.0) as llm:
            t0 = time.perf_counter()
            assert await llm.complete(MESSAGES) == "ok"
            waited = time.perf_counter() - t0
    assert len(server.requests) == 2
    assert waited >= 0.95  # the server's 1 s, not the client's 10 ms


async def test_retry_after_is_capped(key_env: str) -> None:
    replies = [
        FakeReply.error(429, "later", headers=[("Retry-After", "3600")]),
        FakeReply.answer("ok"),
    ]
    with FakeChatServer(replies) as server:
        async with _client(server, key_env, max_backoff=0.05) as llm:
            t0 = time.perf_counter()
            assert await llm.complete(MESSAGES) == "ok"
            assert time.perf_counter() - t0 < 2.0


async def test_500_then_success(key_env: str) -> None:
    replies = [FakeReply.error(500, "boom"), FakeReply.error(503, "busy"), FakeReply.answer("fine")]
    with FakeChatServer(replies) as server:
        async with _client(server, key_env, max_retries=2) as llm:
            assert await llm.complete(MESSAGES) == "fine"
    assert len(server.requests) == 3


async def test_5xx_exhausts_retries(key_env: str) -> None:
    with FakeChatServer([FakeReply.error(502, "bad gateway")] * 5) as server:
        async with _client(server, key_env, max_retries=2) as llm:
            with pytest.raises(LLMUnavailable, match="502"):
                await llm.complete(MESSAGES)
    assert len(server.requests) == 3  # one try + two retries


async def test_hang_past_timeout(key_env: str) -> None:
    with FakeChatServer([FakeReply.hanging(10.0)] * 3) as server:
        async with _client(server, key_env, timeout=0.3, max_retries=1) as llm:
            t0 = time.perf_counter()
            with pytest.raises(LLMUnavailable, match=r"no answer within 0\.3 s"):
                await llm.complete(MESSAGES)
            elapsed = time.perf_counter() - t0
    assert len(server.requests) == 2
    assert elapsed < 2.5


async def test_malformed_json(key_env: str) -> None:
    with FakeChatServer([FakeReply.raw("{not json")]) as server:
        async with _client(server, key_env) as llm:
            with pytest.raises(LLMResponseError, match="not JSON"):
                await llm.complete(MESSAGES)
    assert len(server.requests) == 1


async def test_404_names_url_and_model(key_env: str) -> None:
    with FakeChatServer([FakeReply.answer("unused")]) as server:
        llm = OpenAIChatClient(
            f"http://127.0.0.1:{server.port}/wrong", "m1", api_key_env=key_env, max_retries=0
        )
        with pytest.raises(LLMResponseError, match="404") as info:
            await llm.complete(MESSAGES)
        await llm.aclose()
    assert "/wrong/chat/completions" in str(info.value) and "'m1'" in str(info.value)


async def test_connection_refused_is_fast_and_retried_once(key_env: str) -> None:
    port = _closed_port()
    llm = OpenAIChatClient(
        f"http://127.0.0.1:{port}/v1", "m", api_key_env=key_env, max_retries=5, backoff=1.0
    )
    t0 = time.perf_counter()
    with pytest.raises(LLMUnavailable, match="connection failed after 2 attempt"):
        await llm.complete(MESSAGES)
    assert time.perf_counter() - t0 < 0.5  # not 1 + 2 + 4 + ... seconds of backoff
    assert llm.requests_sent == 2
    await llm.aclose()


async def test_streaming(key_env: str) -> None:
    pieces: list[str] = []
    with FakeChatServer([FakeReply.streamed(["Hel", "lo, ", "world"])]) as server:
        async with _client(server, key_env, stream=True, on_delta=pieces.append) as llm:
            assert await llm.complete(MESSAGES) == "Hello, world"
    assert pieces == ["Hel", "lo, ", "world"]
    assert server.requests[0].body["stream"] is True


async def test_streaming_error_status(key_env: str) -> None:
    with FakeChatServer([FakeReply.error(401, "nope")]) as server:
        async with _client(server, key_env, stream=True) as llm:
            with pytest.raises(LLMResponseError, match="401"):
                await llm.complete(MESSAGES)


def _mock(handler: httpx.MockTransport) -> OpenAIChatClient:
    return OpenAIChatClient("http://mock/v1", "m", transport=handler, max_retries=0)


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        ({"choices": []}, "choices"),
        ({"id": "x"}, "choices"),
        ({"choices": [{"message": {"content": "   "}}]}, "empty"),
        ([1, 2], "choices"),
    ],
)
async def test_unusable_bodies(payload: object, match: str) -> None:
    transport = httpx.MockTransport(lambda request: httpx.Response(200, json=payload))
    llm = _mock(transport)
    with pytest.raises(LLMResponseError, match=match):
        await llm.complete(MESSAGES)
    await llm.aclose()


async def test_bad_stream_chunk() -> None:
    body = b'data: {"choices": [{"delta": {"content": "a"}}]}\n\ndata: <html>\n\n'
    transport = httpx.MockTransport(
        lambda request: httpx.Response(
            200, content=body, headers={"content-type": "text/event-stream"}
        )
    )
    llm = OpenAIChatClient("http://mock/v1", "m", transport=transport, stream=True)
    with pytest.raises(LLMResponseError, match="streamed event"):
        await llm.complete(MESSAGES)
    await llm.aclose()


async def test_other_4xx_is_a_response_error() -> None:
    transport = httpx.MockTransport(
        lambda request: httpx.Response(400, json={"error": {"message": "context too long"}})
    )
    llm = _mock(transport)
    with pytest.raises(LLMResponseError, match="context too long"):
        await llm.complete(MESSAGES)
    await llm.aclose()


def test_public_url_drops_credentials() -> None:
    assert (
        public_url("https://user:pw@example.org:8443/v1/?key=abc#x")
        == "https://example.org:8443/v1"
    )
    with pytest.raises(GenerationError) as info:
        OpenAIChatClient("https://user:pw@example.org/v1")
    assert "pw" not in str(info.value) and "user:pw" not in str(info.value)


def test_bad_settings() -> None:
    with pytest.raises(ValueError, match="timeout"):
        OpenAIChatClient(timeout=0)
    with pytest.raises(ValueError, match="max_retries"):
        OpenAIChatClient(max_retries=-1)


# ---------------------------------------------------------------------- secrets (SPEC §12)

OTHER_KEY = "sk-proj-OTHERsecret9876543210abcdef"


async def _message_for(key_env: str, reply: FakeReply, **kw: object) -> str:
    with FakeChatServer([reply]) as server:
        async with _client(server, key_env, max_retries=0, **kw) as llm:
            with pytest.raises((LLMResponseError, LLMUnavailable)) as info:
                await llm.complete(MESSAGES)
    return str(info.value)


def _assert_clean(message: str) -> None:
    for secret in (
        KEY,
        KEY[:12],
        KEY[-12:],
        OTHER_KEY,
        OTHER_KEY[:14],
        "dXNlcjpodW50ZXIy",
        "hunter2",
    ):
        assert secret not in message, (secret, message)


async def test_a_non_json_reply_quoting_the_key_is_scrubbed(key_env: str) -> None:
    # a proxy's HTML page that echoes the request headers, key at the start
    html = f"<html>Authorization: Bearer {KEY}</html>"
    message = await _message_for(key_env, FakeReply.raw(html, content_type="text/html"))
    assert "not JSON" in message
    _assert_clean(message)


async def test_a_key_cut_by_the_quote_limit_is_scrubbed_before_the_cut(key_env: str) -> None:
    # the quote keeps 60 characters: the key straddles that limit
    body = "<html>" + "x" * 40 + " " + KEY + "</html>"
    message = await _message_for(key_env, FakeReply.raw(body, content_type="text/html"))
    assert "not JSON" in message
    _assert_clean(message)


async def test_a_malformed_streamed_chunk_quoting_the_key_is_scrubbed(key_env: str) -> None:
    chunk = f"data: {{oops Bearer {KEY} }}\n\n".encode()
    reply = FakeReply(headers=(("Content-Type", "text/event-stream"),), chunks=(chunk,))
    message = await _message_for(key_env, reply, stream=True)
    assert "streamed event" in message
    _assert_clean(message)


@pytest.mark.parametrize(
    "echo",
    [
        f"bad header Authorization: Bearer {OTHER_KEY}",
        "bad header authorization: Basic dXNlcjpodW50ZXIy",
        f'headers: {{"Authorization": "Bearer {OTHER_KEY}"}}',
        "upstream http://user:hunter2@10.0.0.7:8080/v1 refused",
        f"your key {OTHER_KEY} is revoked",
    ],
)
async def test_echoed_authorization_values_and_userinfo_are_scrubbed(
    key_env: str, echo: str
) -> None:
    for reply in (FakeReply.error(400, echo), FakeReply.raw(echo, status=400)):
        message = await _message_for(key_env, reply)
        assert "400" in message
        _assert_clean(message)


async def test_a_5xx_body_echoing_the_key_is_scrubbed(key_env: str) -> None:
    message = await _message_for(key_env, FakeReply.raw(f"oops {KEY}", status=503))
    assert "503" in message
    _assert_clean(message)


def test_userinfo_in_the_base_url_is_refused_before_any_request() -> None:
    with FakeChatServer([FakeReply.answer("unused")]) as server:
        url = f"http://user:hunter2@127.0.0.1:{server.port}/v1"
        with pytest.raises(GenerationError, match="user name or password") as info:
            OpenAIChatClient(url)
    assert "hunter2" not in str(info.value) and not server.requests


# ---------------------------------------------------------------------- reply size cap


async def test_a_reply_over_the_cap_is_refused(key_env: str) -> None:
    huge = FakeReply.answer("x" * 50_000)
    with FakeChatServer([huge]) as server:
        async with _client(server, key_env, max_reply_bytes=10_000) as llm:
            with pytest.raises(LLMResponseError, match="larger than 10000 bytes"):
                await llm.complete(MESSAGES)
    assert len(server.requests) == 1  # not retried


async def test_a_chunked_reply_over_the_cap_is_refused_while_reading() -> None:
    # no Content-Length: the cap is enforced while the body streams in
    async def body() -> AsyncIterator[bytes]:
        for _ in range(1000):
            yield b"x" * 65536  # 64 MB if it were all read

    seen: list[int] = []

    async def counting() -> AsyncIterator[bytes]:
        async for chunk in body():
            seen.append(len(chunk))
            yield chunk

    transport = httpx.MockTransport(lambda request: httpx.Response(200, content=counting()))
    llm = OpenAIChatClient(
        "http://mock/v1", "m", transport=transport, max_retries=0, max_reply_bytes=200_000
    )
    with pytest.raises(LLMResponseError, match="larger than 200000 bytes"):
        await llm.complete(MESSAGES)
    await llm.aclose()
    assert sum(seen) < 400_000  # stopped reading at the cap


async def test_a_streamed_reply_over_the_cap_is_refused(key_env: str) -> None:
    pieces = ["word " * 100] * 100  # ~60 kB of events
    with FakeChatServer([FakeReply.streamed(pieces)]) as server:
        async with _client(server, key_env, stream=True, max_reply_bytes=20_000) as llm:
            with pytest.raises(LLMResponseError, match="larger than 20000 bytes"):
                await llm.complete(MESSAGES)


async def test_a_streamed_line_without_end_over_the_cap_is_refused(key_env: str) -> None:
    # one "line" that never ends: aiter_lines() would buffer all of it
    chunk = b"data: " + b"x" * 60_000
    reply = FakeReply(headers=(("Content-Type", "text/event-stream"),), chunks=(chunk,))
    with FakeChatServer([reply]) as server:
        async with _client(server, key_env, stream=True, max_reply_bytes=20_000) as llm:
            with pytest.raises(LLMResponseError, match="larger than 20000 bytes"):
                await llm.complete(MESSAGES)


async def test_streaming_split_across_chunks_still_reads(key_env: str) -> None:
    event = b'data: {"choices": [{"delta": {"content": "\xc3\xa9t\xc3\xa9"}}]}\n\ndata: [DONE]\n\n'
    chunks = tuple(event[i : i + 7] for i in range(0, len(event), 7))  # splits inside UTF-8
    reply = FakeReply(headers=(("Content-Type", "text/event-stream"),), chunks=chunks)
    with FakeChatServer([reply]) as server:
        async with _client(server, key_env, stream=True) as llm:
            assert await llm.complete(MESSAGES) == "été"
