"""Exports are limited over all clients, not only per client (the per-address rate limit is
in tests/test_guard.py)."""

from __future__ import annotations

import threading
import types
from unittest import mock

from app.view.exporter import MAX_CONCURRENT_EXPORTS, Exporter
from tests.ws_client import wait_until


def test_at_most_a_few_exports_are_in_flight_over_all_clients():
    release = threading.Event()
    entered: list[int] = []

    class Client:
        def __init__(self, client_id: int) -> None:
            self.client_id = client_id

        def send_file_download(self, name, data, **kwargs) -> None:
            entered.append(self.client_id)
            release.wait(60)  # the download is still being built or queued

    frame = types.SimpleNamespace(robot=types.SimpleNamespace(name="ur5"))
    exporter = Exporter(server=None, latest=lambda: frame)
    with mock.patch("app.view.exporter.frame_csv", lambda f: b"csv"):
        clicks = [
            threading.Thread(target=exporter.on_click, args=(types.SimpleNamespace(client=Client(i)),))
            for i in range(40)
        ]
        for t in clicks:  # 40 clients click at once
            t.start()
        wait_until(lambda: exporter.dropped + len(entered) == 40, what="every click admitted or dropped")
        assert len(entered) == MAX_CONCURRENT_EXPORTS and exporter.dropped == 40 - MAX_CONCURRENT_EXPORTS
        release.set()
        for t in clicks:
            t.join(60)
        assert exporter.sent == MAX_CONCURRENT_EXPORTS
        exporter.on_click(types.SimpleNamespace(client=Client(99)))  # once they are done, the next one exports
    assert exporter.sent == MAX_CONCURRENT_EXPORTS + 1
