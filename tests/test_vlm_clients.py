"""The VLM clients through the real openai and google-genai SDKs, against local servers on the
loopback that speak each wire protocol: images and schema on the wire, retries honouring
Retry-After, one-line failures, the reply cache, token counts, and the key kept out of sight."""

from __future__ import annotations

import base64
import io
import json
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

from aas_plan import Plan, load_bddl, plan
from aas_plan.errors import EXIT_BAD_INPUT
from aas_plan.segments import DemoInfo, Segmentation, VLMSegmenter, build_prompt, response_schema
from aas_plan.vlm import ReplyCache, VLMClient, VLMError, default_cache_dir, vlm_client
from aas_plan.vlm.cache import request_key
from aas_plan.vlm.gemini import gemini_schema
from aas_plan.vlm.retries import backoff, retry_after

ROOT = Path(__file__).resolve().parents[1]
KEY = "sk-PLANTED-KEY-123"
GEMINI_MODEL = "gemini-2.5-pro"
OPENAI_MODEL = "Qwen/Qwen2.5-VL-7B-Instruct"


def _image(fmt: str, color: tuple[int, int, int]) -> bytes:
    out = io.BytesIO()
    Image.new("RGB", (4, 3), color).save(out, format=fmt)
    return out.getvalue()


PNG = _image("PNG", (200, 30, 30))
JPEG = _image("JPEG", (30, 200, 30))
assert PNG.startswith(b"\x89PNG") and JPEG.startswith(b"\xff\xd8")

SYSTEM = "You segment robot demonstrations."
MESSAGES: list[dict[str, Any]] = [
    {"role": "system", "content": [{"type": "text", "text": SYSTEM}]},
    {
        "role": "user",
        "content": [
            {"type": "text", "text": "frame 0"},
            {"type": "image", "frame": 0, "data": PNG, "mime": "image/png"},
            {"type": "text", "text": "frame 9"},
            {"type": "image", "frame": 9, "data": JPEG, "mime": "image/jpeg"},
        ],
    },
]
SCHEMA = {"type": "object", "properties": {"segments": {"type": "array"}}, "required": ["segments"]}


# --- the servers -------------------------------------------------------------------------------


@dataclass
class Answer:
    """One scripted answer: a reply text (200), or an HTTP error status, or a hang; ``delay``:
    seconds taken before answering (so that requests sent at once overlap)."""

    text: str = '{"segments": []}'
    status: int = 200
    headers: dict[str, str] = field(default_factory=dict)
    hang: bool = False
    delay: float = 0.0


@dataclass
class Seen:
    method: str
    path: str
    headers: dict[str, str]
    body: dict[str, Any]


def _openai_body(text: str, model: str) -> dict[str, Any]:
    return {
        "id": "chatcmpl-1",
        "object": "chat.completion",
        "created": 1700000000,
        "model": model,
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 120, "completion_tokens": 30, "total_tokens": 150},
    }


def _gemini_body(text: str, model: str) -> dict[str, Any]:
    return {
        "candidates": [
            {"content": {"role": "model", "parts": [{"text": text}]}, "finishReason": "STOP", "index": 0}
        ],
        "usageMetadata": {"promptTokenCount": 250, "candidatesTokenCount": 40, "totalTokenCount": 290},
        "modelVersion": model,
        "responseId": "r-1",
    }


class FakeProvider:
    """A ThreadingHTTPServer on 127.0.0.1 (port 0) answering ``path``'s POSTs from a script
    (the last answer repeats), recording every request and the most it had in hand at once."""

    def __init__(self, path: str, body: Callable[[str, str], dict[str, Any]], model: str) -> None:
        self.path, self.body, self.model = path, body, model
        self.script: list[Answer] = [Answer()]
        self.seen: list[Seen] = []
        self.release = threading.Event()
        self.in_flight = self.most_in_flight = 0
        lock = threading.Lock()
        provider = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:
                raw = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                headers = {k.lower(): v for k, v in self.headers.items()}
                provider.seen.append(Seen("POST", self.path, headers, json.loads(raw or b"{}")))
                answer = provider.script.pop(0) if len(provider.script) > 1 else provider.script[0]
                with lock:
                    provider.in_flight += 1
                    provider.most_in_flight = max(provider.most_in_flight, provider.in_flight)
                time.sleep(answer.delay)
                with lock:
                    provider.in_flight -= 1
                if answer.hang:
                    provider.release.wait(10)
                    return
                if self.path != provider.path:
                    answer = Answer(status=404, text="no such path")
                if answer.status == 200:
                    payload = provider.body(answer.text, provider.model)
                else:
                    payload = {"error": {"code": answer.status, "message": answer.text, "status": "ERR"}}
                data = json.dumps(payload).encode()
                self.send_response(answer.status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                for name, value in answer.headers.items():
                    self.send_header(name, value)
                self.end_headers()
                self.wfile.write(data)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.server.block_on_close = False
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, args=(0.05,), daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.release.set()
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def openai_server() -> Iterator[FakeProvider]:
    server = FakeProvider("/v1/chat/completions", _openai_body, OPENAI_MODEL)
    yield server
    server.close()


@pytest.fixture
def gemini_server() -> Iterator[FakeProvider]:
    server = FakeProvider(f"/v1beta/models/{GEMINI_MODEL}:generateContent", _gemini_body, GEMINI_MODEL)
    yield server
    server.close()


@pytest.fixture(params=["openai", "gemini"])
def provider(request: pytest.FixtureRequest) -> Iterator[tuple[str, FakeProvider]]:
    """Each provider's spec and server, for the tests both must pass alike."""
    if request.param == "openai":
        server = FakeProvider("/v1/chat/completions", _openai_body, OPENAI_MODEL)
        yield f"openai:{OPENAI_MODEL}", server
    else:
        server = FakeProvider(f"/v1beta/models/{GEMINI_MODEL}:generateContent", _gemini_body, GEMINI_MODEL)
        yield f"gemini:{GEMINI_MODEL}", server
    server.close()


def _base_url(spec: str, server: FakeProvider) -> str:
    return server.url + "/v1" if spec.startswith("openai:") else server.url


def _client(spec: str, url: str, cache: Path | None, **options: Any) -> tuple[VLMClient, list[float]]:
    slept: list[float] = []
    client = vlm_client(spec, base_url=url, api_key=KEY, cache=cache, sleep=slept.append, **options)
    return client, slept


# --- the wire ----------------------------------------------------------------------------------


def test_openai_wire_carries_frames_as_data_urls_and_the_schema(
    openai_server: FakeProvider, tmp_path: Path
) -> None:
    openai_server.script = [Answer('{"segments": [1]}')]
    client, _ = _client(f"openai:{OPENAI_MODEL}", openai_server.url + "/v1", tmp_path)
    assert client.accepts_schema
    assert client(MESSAGES, schema=SCHEMA) == '{"segments": [1]}'
    (seen,) = openai_server.seen
    assert seen.path == "/v1/chat/completions"
    assert seen.headers["authorization"] == f"Bearer {KEY}"
    body = seen.body
    assert body["model"] == OPENAI_MODEL
    assert body["messages"][0] == {"role": "system", "content": SYSTEM}
    user = body["messages"][1]
    assert user["role"] == "user"
    assert [p["type"] for p in user["content"]] == ["text", "image_url", "text", "image_url"]
    urls = [p["image_url"]["url"] for p in user["content"] if p["type"] == "image_url"]
    assert urls == [
        "data:image/png;base64," + base64.b64encode(PNG).decode(),
        "data:image/jpeg;base64," + base64.b64encode(JPEG).decode(),
    ]
    assert body["response_format"] == {
        "type": "json_schema",
        "json_schema": {"name": "segmentation", "schema": SCHEMA, "strict": False},
    }
    assert client.usage == [
        {"provider": "openai", "model": OPENAI_MODEL, "prompt_tokens": 120, "completion_tokens": 30}
    ]
    assert client.totals() == {"requests": 1, "cache_hits": 0, "prompt_tokens": 120, "completion_tokens": 30}


def test_gemini_wire_carries_frames_as_inline_data_and_the_schema(
    gemini_server: FakeProvider, tmp_path: Path
) -> None:
    assistant = {"role": "assistant", "content": [{"type": "text", "text": "not JSON"}]}
    again = {"role": "user", "content": [{"type": "text", "text": "again"}]}
    client, _ = _client(f"gemini:{GEMINI_MODEL}", gemini_server.url, tmp_path)
    assert client([*MESSAGES, assistant, again], schema=SCHEMA) == '{"segments": []}'
    (seen,) = gemini_server.seen
    assert seen.path == f"/v1beta/models/{GEMINI_MODEL}:generateContent"
    assert seen.headers["x-goog-api-key"] == KEY
    body = seen.body
    assert body["systemInstruction"]["parts"] == [{"text": SYSTEM}]
    assert [c["role"] for c in body["contents"]] == ["user", "model", "user"]
    parts = body["contents"][0]["parts"]
    assert [p.get("text") for p in parts] == ["frame 0", None, "frame 9", None]
    # the SDK writes the Blob's bytes as URL-safe base64 and its type as "mime_type" (the API
    # reads both alphabets and both spellings)
    blobs = [p["inlineData"] for p in parts[1::2]]
    assert [base64.urlsafe_b64decode(b["data"]) for b in blobs] == [PNG, JPEG]
    assert [b.get("mimeType", b.get("mime_type")) for b in blobs] == ["image/png", "image/jpeg"]
    assert body["contents"][1]["parts"] == [{"text": "not JSON"}]
    assert body["generationConfig"] == {"responseMimeType": "application/json", "responseJsonSchema": SCHEMA}
    assert client.usage == [
        {"provider": "gemini", "model": GEMINI_MODEL, "prompt_tokens": 250, "completion_tokens": 40}
    ]
    assert client.totals()["prompt_tokens"] == 250


def test_no_schema_sends_no_response_format(provider: tuple[str, FakeProvider]) -> None:
    spec, server = provider
    client, _ = _client(spec, _base_url(spec, server), None)
    client(MESSAGES)
    body = server.seen[0].body
    assert "response_format" not in body
    assert "responseJsonSchema" not in body.get("generationConfig", {})


def test_an_image_part_without_bytes_is_an_error_naming_its_frame(
    provider: tuple[str, FakeProvider],
) -> None:
    spec, server = provider
    client, _ = _client(spec, _base_url(spec, server), None)
    bare = [{"role": "user", "content": [{"type": "image", "frame": 42}]}]
    with pytest.raises(VLMError, match="frame 42 has no image bytes") as err:
        client(bare)
    assert err.value.exit_code == EXIT_BAD_INPUT == 2
    assert server.seen == [] and client.requests == 0


# --- the segmenter -----------------------------------------------------------------------------

SCENE = load_bddl(ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl")
PLAN = plan(SCENE)
assert isinstance(PLAN, Plan)
T = 300
LABELS = [(s.op, list(s.args)) for s in PLAN.steps]


def _reply(ends: list[int]) -> str:
    starts = [0, *(e + 1 for e in ends[:-1])]
    return json.dumps(
        {
            "segments": [
                {"op": op, "args": args, "start": s, "end": e, "confidence": 0.9}
                for (op, args), s, e in zip(LABELS, starts, ends, strict=True)
            ]
        }
    )


class WithFrames:
    """Fills every image part's bytes (what the frames module does) and asks the client."""

    accepts_schema = True

    def __init__(self, client: VLMClient) -> None:
        self.client = client

    def __call__(self, messages: list[dict[str, Any]], schema: dict[str, Any] | None = None) -> str:
        filled = [
            {
                **m,
                "content": [
                    {**p, "data": PNG, "mime": "image/png"} if p["type"] == "image" else p
                    for p in m["content"]
                ],
            }
            for m in messages
        ]
        return self.client(filled, schema=schema)


def test_gemini_gets_the_schema_in_its_subset_allowing_the_same_replies() -> None:
    """No $schema, no const, no boolean items; a reply the schema allows it allows, and one it
    refuses (a wrong label, a wrong count) it refuses."""
    import jsonschema

    schema = response_schema(PLAN, T)
    sent = gemini_schema(schema)
    text = json.dumps(sent)
    assert "$schema" not in sent and '"const"' not in text and '"items": false' not in text
    good = json.loads(_reply([79, 159, 239, 299]))
    wrong_op = json.loads(_reply([79, 159, 239, 299]))
    wrong_op["segments"][0]["op"] = "close"
    wrong_args = json.loads(_reply([79, 159, 239, 299]))
    wrong_args["segments"][0]["args"] = ["nothing"]
    short_ = {"segments": good["segments"][:-1]}
    for reply in (good, wrong_op, wrong_args, short_):
        allowed = jsonschema.Draft202012Validator(schema).is_valid(reply)
        assert jsonschema.Draft202012Validator(sent).is_valid(reply) == allowed
    assert jsonschema.Draft202012Validator(sent).is_valid(good)
    assert not jsonschema.Draft202012Validator(sent).is_valid(wrong_op)


def test_a_malformed_reply_then_a_good_one_through_the_segmenter(
    provider: tuple[str, FakeProvider], tmp_path: Path
) -> None:
    spec, server = provider
    server.script = [Answer("the robot opens the drawer first"), Answer(_reply([79, 159, 239, 299]))]
    client, _ = _client(spec, _base_url(spec, server), tmp_path)
    result = VLMSegmenter(WithFrames(client), keyframe_budget=4).segment(DemoInfo("demo_1", T), SCENE, PLAN)
    assert isinstance(result, Segmentation) and result.demo == "demo_1"
    assert [s.end for s in result.segments] == [79, 159, 239, 299]
    assert len(server.seen) == 2 and client.requests == 2 and len(client.usage) == 2
    schema = response_schema(PLAN, T)
    first, second = (s.body for s in server.seen)
    if spec.startswith("openai:"):
        assert first["response_format"]["json_schema"]["schema"] == schema
        assert sum(p["type"] == "image_url" for p in first["messages"][1]["content"]) == 4
        assert second["messages"][2] == {"role": "assistant", "content": "the robot opens the drawer first"}
        assert "the reply is not JSON" in second["messages"][3]["content"][0]["text"]
    else:
        sent = first["generationConfig"]["responseJsonSchema"]
        assert sent == gemini_schema(schema) and "$schema" not in sent and '"const"' not in json.dumps(sent)
        assert sum("inlineData" in p for p in first["contents"][0]["parts"]) == 4
        assert second["contents"][1] == {
            "role": "model",
            "parts": [{"text": "the robot opens the drawer first"}],
        }
        assert "the reply is not JSON" in second["contents"][2]["parts"][0]["text"]


# --- retries and failures ----------------------------------------------------------------------


def test_a_429_is_retried_after_the_wait_it_asks_for(
    provider: tuple[str, FakeProvider], tmp_path: Path
) -> None:
    spec, server = provider
    server.script = [Answer("slow down", status=429, headers={"Retry-After": "1"}), Answer("ok")]
    client, slept = _client(spec, _base_url(spec, server), tmp_path)
    assert client(MESSAGES) == "ok"
    assert slept == [1.0]
    assert len(server.seen) == 2 and client.requests == 2 and len(client.usage) == 1


def test_server_errors_back_off_exponentially_then_fail_in_one_line(
    provider: tuple[str, FakeProvider],
) -> None:
    spec, server = provider
    server.script = [Answer("overloaded", status=503)]
    client, slept = _client(spec, _base_url(spec, server), None, max_retries=3)
    with pytest.raises(VLMError) as err:
        client(MESSAGES)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{spec} at 127.0.0.1:{server.server.server_address[1]}: HTTP 503")
    assert "overloaded" in message and "after 4 attempts" in message
    assert len(server.seen) == 4 and client.requests == 4
    assert len(slept) == 3
    for attempt, wait in enumerate(slept):  # base 1 s, doubling, half to all of it (jitter)
        assert 2**attempt / 2 <= wait <= 2**attempt


@pytest.mark.parametrize(("status", "what"), [(401, "HTTP 401: the key was refused"), (404, "HTTP 404")])
def test_refusals_are_not_retried(provider: tuple[str, FakeProvider], status: int, what: str) -> None:
    spec, server = provider
    server.script = [Answer(f"bad key {KEY}", status=status)]
    client, slept = _client(spec, _base_url(spec, server), None)
    with pytest.raises(VLMError, match=what) as err:
        client(MESSAGES)
    assert len(server.seen) == 1 and slept == []
    assert "\n" not in str(err.value) and KEY not in str(err.value)
    assert err.value.__cause__ is None and err.value.__suppress_context__


def test_a_server_that_never_answers_times_out(provider: tuple[str, FakeProvider]) -> None:
    spec, server = provider
    server.script = [Answer(hang=True)]
    client, slept = _client(spec, _base_url(spec, server), None, timeout=0.5, max_retries=1)
    with pytest.raises(VLMError, match=r"timed out after 0\.5 s \(after 2 attempts\)$") as err:
        client(MESSAGES)
    assert str(err.value).startswith(f"{spec} at 127.0.0.1:")
    assert len(server.seen) == 2 and len(slept) == 1


def test_a_closed_port_is_unreachable(provider: tuple[str, FakeProvider]) -> None:
    spec, _ = provider
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    url = f"http://127.0.0.1:{port}" + ("/v1" if spec.startswith("openai:") else "")
    client, slept = _client(spec, url, None, max_retries=2)
    with pytest.raises(VLMError, match=rf"^{spec} at 127\.0\.0\.1:{port}: unreachable") as err:
        client(MESSAGES)
    assert "\n" not in str(err.value) and "after 3 attempts" in str(err.value)
    assert client.requests == 3 and len(slept) == 2


def test_retry_after_reads_seconds_and_http_dates() -> None:
    assert retry_after({"Retry-After": "3"}) == 3.0
    assert retry_after({"retry-after-ms": "1500"}) == 1.5
    assert retry_after({"Retry-After": "Wed, 21 Oct 2015 07:28:10 GMT"}, now=1445412480.0) == 10.0
    assert retry_after({"Retry-After": "Wed, 21 Oct 2015 07:28:00 GMT"}, now=1445412490.0) == 0.0
    assert retry_after({"Retry-After": "soon"}) is None and retry_after({}) is None
    assert backoff(3, asked=2.5) == 2.5 and 30 <= backoff(20) <= 60


# --- the cache ---------------------------------------------------------------------------------


def test_a_second_identical_call_comes_from_the_cache(
    provider: tuple[str, FakeProvider], tmp_path: Path
) -> None:
    spec, server = provider
    server.script = [Answer("first")]
    client, _ = _client(spec, _base_url(spec, server), tmp_path / "cache")
    assert client(MESSAGES, schema=SCHEMA) == "first"
    again, _ = _client(spec, _base_url(spec, server), tmp_path / "cache")  # a new client, same folder
    assert again(MESSAGES, schema=SCHEMA) == "first"
    assert len(server.seen) == 1 and again.requests == 0 and again.cache_hits == 1 and again.usage == []
    (entry,) = (tmp_path / "cache").glob("*.json")
    stored = json.loads(entry.read_text())
    assert stored["reply"] == "first" and stored["usage"]["prompt_tokens"] > 0
    # other images, another schema or no schema: asked again
    other = [MESSAGES[0], {**MESSAGES[1], "content": [{**MESSAGES[1]["content"][1], "data": JPEG}]}]
    again(other, schema=SCHEMA)
    again(MESSAGES)
    assert len(server.seen) == 3 and again.cache_hits == 1


def test_the_cache_key_hashes_image_bytes_and_ignores_the_api_key() -> None:
    key = request_key("openai", "m", None, MESSAGES, SCHEMA)
    assert key == request_key("openai", "m", None, [dict(m) for m in MESSAGES], dict(SCHEMA))
    assert key != request_key("openai", "m", "http://127.0.0.1:1/v1", MESSAGES, SCHEMA)
    assert key != request_key("gemini", "m", None, MESSAGES, SCHEMA)
    assert key != request_key("openai", "m", None, MESSAGES, None)
    assert len(key) == 64


def test_cache_none_sends_every_time(provider: tuple[str, FakeProvider]) -> None:
    spec, server = provider
    client, _ = _client(spec, _base_url(spec, server), None)
    client(MESSAGES)
    client(MESSAGES)
    assert len(server.seen) == 2 and client.cache_hits == 0 and client.cache is None


def test_the_default_cache_folder(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("AAS_PLAN_CACHE", str(tmp_path / "mine"))
    assert default_cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("AAS_PLAN_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "aas_plan" / "vlm"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_cache_dir() == tmp_path / "home" / ".cache" / "aas_plan" / "vlm"
    monkeypatch.setenv("AAS_PLAN_CACHE", str(tmp_path / "env"))
    client = vlm_client("openai:m", base_url="http://127.0.0.1:1/v1")
    assert isinstance(client.cache, ReplyCache) and client.cache.folder == tmp_path / "env"


# --- the key -----------------------------------------------------------------------------------


def test_the_key_is_in_no_cache_file_message_or_repr(
    provider: tuple[str, FakeProvider], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec, server = provider
    variable = "OPENAI_API_KEY" if spec.startswith("openai:") else "GEMINI_API_KEY"
    monkeypatch.setenv(variable, KEY)
    server.script = [Answer("ok"), Answer(f"the key {KEY} is wrong", status=400)]
    client = vlm_client(spec, base_url=_base_url(spec, server), cache=tmp_path, sleep=lambda _: None)
    assert client(MESSAGES, schema=SCHEMA) == "ok"
    with pytest.raises(VLMError) as err:
        client(MESSAGES[1:])
    assert KEY in str(server.seen[0].headers)  # it was sent, as it must be
    assert "HTTP 400" in str(err.value) and "***" in str(err.value)
    shown = [str(err.value), repr(err.value), repr(client), str(client), repr(vars(client).get("cache"))]
    assert not any(KEY in s for s in shown), shown
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert files and not any(KEY.encode() in p.read_bytes() for p in files)
    assert repr(client).startswith(f"{type(client).__name__}({spec}, base_url='{server.url}")


def test_no_key_without_a_local_server_says_which_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("OPENAI_API_KEY", "GEMINI_API_KEY", "GOOGLE_API_KEY"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(VLMError, match="set OPENAI_API_KEY"):
        vlm_client("openai:gpt-4o", cache=None)
    with pytest.raises(VLMError, match="set GEMINI_API_KEY or GOOGLE_API_KEY"):
        vlm_client("gemini:gemini-2.5-pro", cache=None)
    monkeypatch.setenv("GOOGLE_API_KEY", KEY)
    assert KEY not in repr(vlm_client("gemini:gemini-2.5-pro", cache=None))
    with pytest.raises(VLMError, match="unknown VLM 'claude:x'"):
        vlm_client("claude:x")


def test_the_prompt_through_a_client_needs_its_frames_filled(openai_server: FakeProvider) -> None:
    messages = build_prompt(SCENE, PLAN, [0, 299], T)
    client, _ = _client(f"openai:{OPENAI_MODEL}", openai_server.url + "/v1", None)
    with pytest.raises(VLMError, match="frame 0 has no image bytes"):
        client(messages)


def test_the_sdks_are_imported_only_when_a_client_is_built() -> None:
    import subprocess
    import sys

    code = (
        "import sys, aas_plan, aas_plan.vlm, aas_plan.segments\n"
        "print(sorted(m for m in sys.modules if m.startswith(('openai', 'google.genai'))))\n"
        "aas_plan.vlm.vlm_client('openai:m', base_url='http://127.0.0.1:1/v1', cache=None)\n"
        "print('openai' in sys.modules, 'google.genai' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.splitlines() == ["[]", "True False"]
