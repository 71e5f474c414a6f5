"""The replay's web server: viser's own client, its file playback, and the recording, all served offline.

viser's client plays a ``.viser`` file back when its page is opened with ``?playbackPath=URL``: a timeline
scrubber, play/pause and speed, no websocket. :class:`Player` serves that client's build (the files viser
ships in ``viser/client/build``) and the recording's members from memory, on ``host:port``, with the standard
library's threaded HTTP server: nothing is fetched from the network. ``/`` redirects to the page that plays
``/recording.viser``; ``/plots.csv``, ``/scenario.json`` and ``/meta.json`` are the recording's other members.
"""

from __future__ import annotations

import mimetypes
import threading
from functools import partial
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

import viser

from app.session.recording_file import Recording

CLIENT_BUILD = Path(viser.__file__).resolve().parent / "client" / "build"
"""viser's client, as its own server serves it."""
PLAYBACK_PAGE = "/?playbackPath=/recording.viser"


class _Handler(BaseHTTPRequestHandler):
    def __init__(self, *args, files: dict[str, tuple[bytes, str]], **kwargs) -> None:
        self.files = files
        super().__init__(*args, **kwargs)

    def log_message(self, format: str, *args) -> None:  # quiet: the CLI prints the URL, not every request
        return

    def do_GET(self) -> None:
        parts = urlsplit(self.path)
        path = unquote(parts.path)
        if path == "/" and not parts.query:
            self.send_response(HTTPStatus.FOUND)
            self.send_header("Location", PLAYBACK_PAGE)
            self.end_headers()
            return
        if path in self.files:
            body, kind = self.files[path]
        else:
            target = (CLIENT_BUILD / path.lstrip("/")).resolve() if path != "/" else CLIENT_BUILD / "index.html"
            if not target.is_relative_to(CLIENT_BUILD) or not target.is_file():  # no way out of the build
                self.send_error(HTTPStatus.NOT_FOUND)
                return
            body, kind = target.read_bytes(), mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)


class Player:
    """Serves one recording until :meth:`stop`.

    Args:
        recording: The checked recording (:func:`app.session.recording_file.read_recording`).
        host: Address to listen on.
        port: Port, 0 for any free one.
    """

    def __init__(self, recording: Recording, host: str = "127.0.0.1", port: int = 0) -> None:
        import json

        self.files = {
            "/recording.viser": (recording.scene, "application/octet-stream"),
            "/plots.csv": (recording.plots_csv, "text/csv"),
            "/scenario.json": (recording.scenario, "application/json"),
            "/meta.json": ((json.dumps(recording.meta, indent=2) + "\n").encode(), "application/json"),
        }
        self.server = ThreadingHTTPServer((host, port), partial(_Handler, files=self.files))
        self.server.daemon_threads = True
        self._thread = threading.Thread(target=self.server.serve_forever, name="fi-demo-replay", daemon=True)

    @property
    def port(self) -> int:
        return int(self.server.server_address[1])

    def url(self, host: str) -> str:
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{self.port}{PLAYBACK_PAGE}"

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self._thread.join(5.0)
