"""Classroom pages for the tests: raw websocket students and teachers, the way a browser speaks.

Each answers the server's request for its stored seat token, as a browser with ``stored`` would.
"""

from __future__ import annotations

from app.guard.viser_hooks import gui_uuid
from tests.ws_client import WsClient, wait_until


class Student:
    """A raw websocket client that answers the seat-token request as a browser with ``stored`` would."""

    def __init__(self, port: int, stored: str | None = None, path: str = "") -> None:
        self.ws = WsClient(port, f"http://127.0.0.1:{port}", path=path).handshake()
        request = self.ws.wait_for(lambda m: m["type"] == "LocalStorageGetItemRequestMessage", timeout=60)
        self.ws.send(
            {
                "type": "LocalStorageGetItemResponseMessage",
                "request_uuid": request["request_uuid"],
                "value": stored,
                "error": None,
            }
        )

    def stored_token(self) -> str:
        """The token the server asked this browser to keep."""
        message = self.ws.wait_for(lambda m: m["type"] == "LocalStorageSetItemMessage", timeout=60)
        return message["value"]

    def markdown(self) -> list[str]:
        self.ws.pump(0.05)
        return [m["props"]["_markdown"] for m in self.ws.messages if m["type"] == "GuiMarkdownMessage"]

    def labels(self) -> set[str]:
        """Labels of every widget and folder the page was sent, and its panel label."""
        self.ws.pump(0.05)
        found = {m["props"].get("label") for m in self.ws.messages if isinstance(m.get("props"), dict)}
        found |= {m.get("label") for m in self.ws.messages if m["type"] == "SetGuiPanelLabelMessage"}
        return {label for label in found if label}

    def uuid_of(self, label: str) -> str:
        """The widget labelled ``label`` on this page."""
        message = self.ws.wait_for(lambda m: isinstance(m.get("props"), dict) and m["props"].get("label") == label)
        return message["uuid"]

    def set_value(self, label: str, value) -> None:
        """Send a new value for the widget labelled ``label``, as the browser does."""
        self.ws.send({"type": "GuiUpdateMessage", "uuid": self.uuid_of(label), "updates": {"value": value}})

    def latest_prop(self, label: str, prop: str):
        """The widget labelled ``label``'s ``prop`` (e.g. value, options) as this page was last told it."""
        self.ws.pump(0.05)
        added = self.ws.wait_for(lambda m: isinstance(m.get("props"), dict) and m["props"].get("label") == label, 60)
        values = [added["value"] if prop == "value" else added["props"][prop]] + [
            m["updates"][prop]
            for m in self.ws.messages
            if m["type"] == "GuiUpdateMessage" and m["uuid"] == added["uuid"] and prop in m["updates"]
        ]
        return values[-1]

    def scene_messages(self, kind: str, prefix: str) -> list[dict]:
        """The scene messages of type ``kind`` for nodes under ``prefix`` this page was sent, oldest first."""
        self.ws.pump(0.05)
        return [m for m in self.ws.messages if m["type"] == kind and str(m.get("name", "")).startswith(prefix)]

    def latest_markdown(self, first: str) -> str:
        """The content now of the markdown widget that was sent with ``first`` (waiting for it to be sent)."""
        self.ws.pump(0.05)
        added = self.ws.wait_for(lambda m: m["type"] == "GuiMarkdownMessage" and m["props"]["_markdown"] == first, 60)
        uuid = added["uuid"]
        texts = [first] + [
            m["updates"]["_markdown"]
            for m in self.ws.messages
            if m["type"] == "GuiUpdateMessage" and m["uuid"] == uuid and "_markdown" in m["updates"]
        ]
        return texts[-1]


def seated(room, count: int) -> list:
    """The views of ``count`` students, by seat number, once each is built."""
    wait_until(lambda: len(room.views()) == count, timeout=120, what=f"{count} views built")
    by_client = room.views()
    return [by_client[seat.client_id] for seat in room.seats.seats() if seat.client_id in by_client]


def update(handle, value) -> dict:
    return {"type": "GuiUpdateMessage", "uuid": gui_uuid(handle), "updates": {"value": value}}


def gizmo(student: Student, position) -> dict:
    """The target gizmo moved, as the browser says it: echoing the scope (owner) its gizmo came with."""
    added = student.ws.wait_for(lambda m: m["type"] == "TransformControlsMessage" and m["name"] == "/target")
    return {
        "type": "TransformControlsUpdateMessage",
        "name": "/target",
        "wxyz": [1, 0, 0, 0],
        "position": position,
        "owner": added["owner"],
    }


def teacher_page(server, room) -> Student:
    return Student(server.get_port(), path="/teacher/" + room.teacher_token)
