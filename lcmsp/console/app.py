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
in the same browser cannot steer the match.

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
import logging
from importlib import resources
from urllib.parse import urlsplit

from fastapi import FastAPI, WebSocket
from fastapi.responses import Response

from lcmsp.console.live import LiveMatch
from lcmsp.console.messages import MessageError, parse_message

_log = logging.getLogger(__name__)

FRAMES_PER_SECOND = 30
"""The most frames a tab is sent per second (the match itself may step faster)."""
STATIC_FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/console.js": ("console.js", "text/javascript; charset=utf-8"),
    "/console.css": ("console.css", "text/css; charset=utf-8"),
}
"""Route -> (file of ``lcmsp/console/static``, media type): everything the app serves over HTTP."""
_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; connect-src 'self'",
}


def create_app(match: LiveMatch, *, manage_match: bool = True):
    """The FastAPI app of ``match``; with ``manage_match`` the app starts and stops it with the server.

    ``app.state.match`` is the match (tests read the env's style through it).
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


async def _send_loop(websocket, match: LiveMatch, replies: asyncio.Queue) -> None:
    """Send the match's meta once, then new events and the latest frame; stop when the tab has gone."""
    try:
        await websocket.send_json(match.meta)
        event_seq, frame_seq = 0, -1
        while True:
            try:
                reply = await asyncio.wait_for(replies.get(), timeout=1.0 / FRAMES_PER_SECOND)
                await websocket.send_json(reply)
                continue
            except asyncio.TimeoutError:
                pass
            for event in match.events_since(event_seq):
                await websocket.send_json(event)
                event_seq = event["seq"]
            seq, text = match.frame_text()
            if seq != frame_seq and text != "null":
                await websocket.send_text(text)
                frame_seq = seq
    except asyncio.CancelledError:
        raise
    except Exception as error:  # the tab went away mid-send: nothing to do but stop sending
        _log.debug("console client gone: %s", error)


def serve(match: LiveMatch, host: str = "127.0.0.1", port: int = 8000, log_level: str = "warning"):
    """A uvicorn server for ``match`` (not started): ``server.run()`` blocks, ``server.should_exit = True`` stops it."""
    import uvicorn

    config = uvicorn.Config(create_app(match), host=host, port=port, log_level=log_level, ws="websockets-sansio",
                            lifespan="on")
    return uvicorn.Server(config)
