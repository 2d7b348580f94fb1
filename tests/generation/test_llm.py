"""The OpenAI-compatible client against a real local HTTP server (and MockTransport for edges)."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator

import httpx
import pytest

from mentorguide.errors import LLMResponseError, LLMUnavailable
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
    assert "pw" not in repr(OpenAIChatClient("https://user:pw@example.org/v1"))


def test_bad_settings() -> None:
    with pytest.raises(ValueError, match="timeout"):
        OpenAIChatClient(timeout=0)
    with pytest.raises(ValueError, match="max_retries"):
        OpenAIChatClient(max_retries=-1)
