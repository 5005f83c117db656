"""The coach console's web app: the page, its script and style, and one WebSocket per tab.

Why FastAPI and uvicorn: the console needs HTTP for three static files and a
WebSocket for the live stream, which the standard library's ``http.server``
does not speak; FastAPI (on Starlette) gives both in a few lines, its
``TestClient`` drives the WebSocket in tests without a browser, and uvicorn is
an ASGI server that can run in a thread of a test or a benchmark and be told to
stop. Nothing is fetched from elsewhere: the page's script draws on a canvas by
itself, with no build step and no CDN.

What is served is an explicit whitelist (``/``, ``/console.js``,
``/console.css``, read from this package when the app is made); there are no
path parameters and no static-directory mount, so no other file on the machine
is reachable. The WebSocket refuses pages of another origin, so a web site open
in the same browser cannot steer the match, and a server bound to localhost
answers only requests addressed to a loopback name (a site that rebinds its own
name to 127.0.0.1 gets a 400). A tab too slow to take a frame within
:data:`SEND_TIMEOUT_S` is disconnected.

Each tab's connection has a sender task that sends the match's latest frame
(at most :data:`FRAMES_PER_SECOND` a second; a slow tab just skips frames) and
new log events, and a receiver that validates the tab's messages
(:mod:`lcmsp.console.messages`) and hands them to the
:class:`~lcmsp.console.live.LiveMatch`. A refused message is answered to that
tab alone with ``{"type": "error", "message": ...}``.
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import logging
from importlib import resources
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

from fastapi import FastAPI, WebSocket
from fastapi.responses import Response
from starlette.middleware.trustedhost import TrustedHostMiddleware

from lcmsp.console.live import LiveMatch
from lcmsp.console.messages import MessageError, parse_message

if TYPE_CHECKING:
    import uvicorn

_log = logging.getLogger(__name__)

FRAMES_PER_SECOND = 30
"""The most frames a tab is sent per second (the match itself may step faster)."""
STATIC_FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/console.js": ("console.js", "text/javascript; charset=utf-8"),
    "/console.css": ("console.css", "text/css; charset=utf-8"),
}
"""Route -> (file of ``lcmsp/console/static``, media type): everything the app serves over HTTP."""
SEND_TIMEOUT_S = 10.0
"""A tab that has not taken a message for this long is disconnected."""
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1", "[::1]")
"""The Host names a localhost-bound console answers."""
_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; connect-src 'self'",
}


def create_app(match: LiveMatch, *, manage_match: bool = True,
               allowed_hosts: tuple[str, ...] | None = None) -> FastAPI:
    """The FastAPI app of ``match``; with ``manage_match`` the app starts and stops it with the server.

    ``allowed_hosts``: the Host names it answers (None: any). ``app.state.match`` is the match
    (tests read the env's style through it).
    """
    static = resources.files("lcmsp.console") / "static"
    pages = {route: (static.joinpath(name).read_bytes(), media) for route, (name, media) in STATIC_FILES.items()}

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if manage_match:
            await asyncio.get_running_loop().run_in_executor(None, match.start)
        try:
            yield
        finally:
            if manage_match:
                await asyncio.get_running_loop().run_in_executor(None, match.stop)

    app = FastAPI(title="lcmsp coach console", docs_url=None, redoc_url=None, openapi_url=None, lifespan=lifespan)
    app.state.match = match
    if allowed_hosts is not None:
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts))

    def page(route: str):
        body, media = pages[route]

        async def serve_page() -> Response:
            return Response(body, media_type=media, headers=_HEADERS)

        return serve_page

    for route in STATIC_FILES:
        app.add_api_route(route, page(route), methods=["GET"], include_in_schema=False)

    @app.websocket("/ws")
    async def stream(websocket: WebSocket) -> None:
        if not _same_origin(websocket.headers.get("origin"), websocket.headers.get("host")):
            await websocket.close(code=1008, reason="the console only talks to its own page")
            return
        await websocket.accept()
        replies: asyncio.Queue[dict] = asyncio.Queue()
        sender = asyncio.create_task(_send_loop(websocket, match, replies))
        try:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                try:
                    command = parse_message(message.get("text"), match.spec, match.teams,
                                            match.config.max_instruction_chars)
                    match.command(command)
                except MessageError as error:
                    await replies.put({"type": "error", "team": error.team, "message": str(error)})
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    return app


def _same_origin(origin: str | None, host: str | None) -> bool:
    """A browser names the page's origin; it must be this server (tools that send no Origin are let in)."""
    if origin is None:
        return True
    return host is not None and urlsplit(origin).netloc == host


async def _send_loop(websocket: WebSocket, match: LiveMatch, replies: asyncio.Queue) -> None:
    """Send the match's meta once, then new events and the latest frame; stop when the tab has gone."""
    try:
        await websocket.send_json(match.meta)
        # The log's tail comes first, marked as history so that the page logs it without raising old errors.
        event_seq, frame_seq = 0, -1
        for event in match.events_since(0):
            await asyncio.wait_for(websocket.send_json({**event, "history": True}), SEND_TIMEOUT_S)
            event_seq = event["seq"]
        while True:
            try:
                reply = await asyncio.wait_for(replies.get(), timeout=1.0 / FRAMES_PER_SECOND)
            except asyncio.TimeoutError:
                reply = None
            if reply is not None:
                await asyncio.wait_for(websocket.send_json(reply), SEND_TIMEOUT_S)
                continue
            for event in match.events_since(event_seq):
                await asyncio.wait_for(websocket.send_json(event), SEND_TIMEOUT_S)
                event_seq = event["seq"]
            seq, text = match.frame_text()
            if seq != frame_seq and text != "null":
                await asyncio.wait_for(websocket.send_text(text), SEND_TIMEOUT_S)
                frame_seq = seq
    except asyncio.CancelledError:
        raise
    except asyncio.TimeoutError:
        _log.warning("a console tab took no message for %.0f s; disconnecting it", SEND_TIMEOUT_S)
        with contextlib.suppress(Exception):
            await websocket.close(code=1008, reason="too slow")
    except Exception as error:  # the tab went away mid-send: nothing to do but stop sending
        _log.debug("console client gone: %s", error)


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(match: LiveMatch, host: str = "127.0.0.1", port: int = 8000, log_level: str = "warning") -> "uvicorn.Server":
    """A uvicorn server for ``match`` (not started): ``server.run()`` blocks, ``server.should_exit = True`` stops it."""
    import uvicorn

    app = create_app(match, allowed_hosts=LOOPBACK_NAMES if is_loopback(host) else None)
    config = uvicorn.Config(app, host=host, port=port, log_level=log_level, ws="websockets-sansio",
                            lifespan="on")
    return uvicorn.Server(config)
