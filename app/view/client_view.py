"""One browser's own scene and panel: what the view draws on, for a classroom seat (``fi-demo --classroom``).

The view (:class:`app.view.scene.Scene`, :class:`app.view.panel.Panel` and their parts) draws on a
``viser.ViserServer``: its ``gui`` and ``scene`` are shared by every browser. :class:`ClientView` offers the
same surface on one ``viser.ClientHandle`` (its ``client.gui`` and ``client.scene`` reach that browser
only), so a seat's view is the demo's view, unchanged, for one student.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

import viser


class _NoInitialCamera:
    """Late joiners of one browser's view: there are none (the browser's own camera is framed directly)."""

    position: Any = None
    look_at: Any = None
    up: Any = None
    fov: float = 1.3089969389957472  # viser's default, 75 degrees


class ClientView:
    """A ``ViserServer``-like view of one browser (module docstring).

    Args:
        client: The browser's handle.
    """

    records_scene = False
    """viser's scene serialiser records the shared scene only: a seat's scene cannot be recorded."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        self.gui = client.gui
        self.scene = client.scene
        self.initial_camera = _NoInitialCamera()

    def atomic(self) -> AbstractContextManager[None]:
        return self.client.atomic()

    def flush(self) -> None:
        self.client.flush()

    def get_clients(self) -> dict[int, viser.ClientHandle]:
        """The one browser this view draws for."""
        return {self.client.client_id: self.client}

    def send_file_download(self, *args: Any, **kwargs: Any) -> None:
        self.client.send_file_download(*args, **kwargs)

    def on_client_connect(self, callback: Any) -> Any:
        """Nothing to follow: this view lives and dies with its one browser (``app.classroom``)."""
        return callback

    on_client_disconnect = on_client_connect
