"""A canned-answer LLM server on 127.0.0.1, for tests, benchmarks and offline demos.

It speaks the two wire protocols the HTTP clients use, on one port:

* ``POST /v1/chat/completions`` (OpenAI-compatible), answering
  ``{"choices": [{"message": {"role": "assistant", "content": ...}}]}``;
* ``POST /v1/messages`` (Anthropic), answering ``{"content": [{"type": "text", ...}]}``
  and rejecting requests without a key (``x-api-key`` or ``Authorization:
  Bearer``, which the current SDK sends), ``anthropic-version`` or
  ``max_tokens`` as the real API does.

Replies come from a function of the request (or a fixed string). Every request
is recorded (path, headers, JSON body) so a test can check what a client sent,
and a list of HTTP statuses can be queued to make the next requests fail, to
exercise retries. When ``api_key`` is set, a wrong key gets a 401 whose message
repeats the key it was given, as some real servers do, so that the clients'
redaction is tested against the worst case.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Callable

Reply = Callable[[dict], str]


@dataclass
class RecordedRequest:
    """One request the server received."""

    path: str
    headers: dict[str, str]
    """Header names in lower case (HTTP names are case-insensitive)."""
    body: dict


class LoopbackLLMServer:
    """Start with ``with LoopbackLLMServer(reply) as server:``; stops on exit."""

    def __init__(self, reply: Reply | str, *, api_key: str | None = None, delay_s: float = 0.0) -> None:
        self._reply: Reply = (lambda _request: reply) if isinstance(reply, str) else reply
        self.api_key = api_key
        self.delay_s = delay_s
        self.requests: list[RecordedRequest] = []
        self.fail_next: list[int] = []
        """HTTP statuses to answer the next requests with, first one first."""
        self._lock = threading.Lock()
        self._server = ThreadingHTTPServer(("127.0.0.1", 0), self._handler_class())
        self._server.daemon_threads = True
        self._thread = threading.Thread(
            target=self._server.serve_forever, kwargs={"poll_interval": 0.02}, name="loopback-llm", daemon=True
        )

    @property
    def root_url(self) -> str:
        """``http://127.0.0.1:PORT`` (the Anthropic client's base URL)."""
        return f"http://127.0.0.1:{self._server.server_address[1]}"

    @property
    def base_url(self) -> str:
        """``http://127.0.0.1:PORT/v1`` (the OpenAI-compatible client's base URL)."""
        return self.root_url + "/v1"

    def __enter__(self) -> "LoopbackLLMServer":
        self._thread.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def _handler_class(self) -> type[BaseHTTPRequestHandler]:
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, format: str, *args) -> None:  # keep test output clean
                pass

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length") or 0)
                try:
                    body = json.loads(self.rfile.read(length) or b"{}")
                except json.JSONDecodeError:
                    return self._send(400, {"error": {"message": "body is not JSON"}})
                with server._lock:
                    server.requests.append(RecordedRequest(self.path, {k.lower(): v for k, v in self.headers.items()}, body))
                    status = server.fail_next.pop(0) if server.fail_next else None
                if status is not None:
                    extra = {"Retry-After": "0"} if status == 429 else {}
                    return self._send(status, {"error": {"message": f"canned failure {status}"}}, extra)
                if server.delay_s:
                    threading.Event().wait(server.delay_s)
                if self.path == "/v1/chat/completions":
                    return self._chat_completions(body)
                if self.path == "/v1/messages":
                    return self._messages(body)
                self._send(404, {"error": {"message": f"no route {self.path}"}})

            def _chat_completions(self, body: dict) -> None:
                if server.api_key is not None:
                    given = (self.headers.get("Authorization") or "").removeprefix("Bearer ")
                    if given != server.api_key:
                        return self._send(401, {"error": {"message": f"Incorrect API key provided: {given}"}})
                if not isinstance(body.get("messages"), list) or not body.get("model"):
                    return self._send(400, {"error": {"message": "model and messages are required"}})
                text = server._reply(body)
                self._send(200, {
                    "id": f"chatcmpl-{len(server.requests)}",
                    "object": "chat.completion",
                    "model": body["model"],
                    "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
                })

            def _messages(self, body: dict) -> None:
                bearer = (self.headers.get("Authorization") or "").removeprefix("Bearer ")
                given = self.headers.get("x-api-key") or bearer
                if not given or (server.api_key is not None and given != server.api_key):
                    return self._send(401, {"type": "error", "error": {
                        "type": "authentication_error", "message": f"invalid x-api-key: {given}"}})
                if not self.headers.get("anthropic-version"):
                    return self._send(400, {"type": "error", "error": {
                        "type": "invalid_request_error", "message": "anthropic-version header is required"}})
                if not isinstance(body.get("max_tokens"), int) or any(
                    m.get("role") not in ("user", "assistant") for m in body.get("messages", [])
                ):
                    return self._send(400, {"type": "error", "error": {
                        "type": "invalid_request_error", "message": "max_tokens and user/assistant messages are required"}})
                text = server._reply(body)
                self._send(200, {
                    "id": f"msg_{len(server.requests)}",
                    "type": "message",
                    "role": "assistant",
                    "model": body.get("model"),
                    "content": [{"type": "text", "text": text}],
                    "stop_reason": "end_turn",
                })

            def _send(self, status: int, payload: dict, headers: dict[str, str] | None = None) -> None:
                data = json.dumps(payload).encode("utf-8")
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    for name, value in (headers or {}).items():
                        self.send_header(name, value)
                    self.end_headers()
                    self.wfile.write(data)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (a time-out test): there is nobody left to answer

        return Handler
