"""How long the page's slow actions take, measured as a browser sees them (a raw websocket client, no browser).

    python benchmarks/ui_latency.py [--repeats 3] [--quick]

Starts ``python -m app.cli --port 0`` (the UR5, a dragged target) in its own process and connects one raw
client (``tests/ws_client.py``, registered as a tab is). As the page would, it changes the Robot dropdown,
picks a paper case from Task -> Target, clicks the Lessons folder's "Set up this step", "Restore defaults"
and the Export folder's "Download CSV". Each action is timed from the client's message to the answer the user
waits for: the status line's "loaded <robot>", "playing <case>", "lesson: <title>" and "settings restored"
(each after the busy line is gone), and the start of the CSV download. A second time to the same robot or
case finds the robot already loaded (``robots.shared``) and its meshes cached in the view. Prints a table
(median and max over ``--repeats``, s). Goal on a quiet machine: a lesson step and a case load on the robot
shown <= 1 s, a robot switch <= 3 s. A server that exits, or an answer that never comes within 180 s, ends
the run with one line.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

from bench_support import BenchmarkError, Child, run  # benchmarks/ is on sys.path when this script runs

TIMEOUT = 180.0
BUSY = "⏳"


def says(marker: str) -> Callable[[dict[str, Any]], bool]:
    """Predicate: a status-line update containing ``marker`` and no busy sign."""

    def predicate(m: dict[str, Any]) -> bool:
        text = m.get("updates", {}).get("_markdown") if m["type"] == "GuiUpdateMessage" else None
        return isinstance(text, str) and marker in text and BUSY not in text

    return predicate


class Page:
    """The raw client and the widgets it drives (found in the messages the server sent it)."""

    def __init__(self, port: int) -> None:
        from tests.ws_client import WsClient

        self.client = WsClient(port, origin=f"http://127.0.0.1:{port}").handshake()

    def find(self, kind: str, label: str) -> dict[str, Any]:
        """The add message of the widget of this message type and label."""
        try:
            return self.client.wait_for(
                lambda m: m["type"] == kind and m.get("props", {}).get("label") == label, TIMEOUT
            )
        except AssertionError:
            raise BenchmarkError(f"the page has no {kind} labelled {label!r} after {TIMEOUT:g} s") from None

    def timed(self, uuid: str, value: Any, done: Callable[[dict[str, Any]], bool], what: str) -> float:
        """Seconds from setting widget ``uuid`` to ``value`` to the first message ``done`` accepts."""
        self.client.messages.clear()
        start = time.perf_counter()
        self.client.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        try:
            self.client.wait_for(done, TIMEOUT)
        except AssertionError:
            raise BenchmarkError(f"{what}: no answer within {TIMEOUT:g} s") from None
        return time.perf_counter() - start


def measure(page: Page, repeats: int, server: Child) -> dict[str, list[float]]:
    robot = page.find("GuiDropdownMessage", "Robot")["uuid"]
    target = page.find("GuiDropdownMessage", "Target")
    case1 = next(o for o in target["props"]["options"] if "case1" in o.lower() or "case i " in o.lower())
    set_up = page.find("GuiButtonMessage", "Set up this step")["uuid"]
    restore = page.find("GuiButtonMessage", "Restore defaults")["uuid"]
    export = page.find("GuiButtonMessage", "Download CSV")["uuid"]
    drag = next(o for o in target["props"]["options"] if "drag" in o.lower())
    page.client.pump(2.0)
    times: dict[str, list[float]] = {}

    def note(name: str, seconds: float) -> None:
        times.setdefault(name, []).append(seconds)
        server.check_alive()

    for k in range(repeats):
        again = " again" if k else ""
        note(f"robot switch to the Puma 560{again}", page.timed(robot, "puma560", says("loaded puma560"), "switch"))
        note("robot switch back to the UR5", page.timed(robot, "ur5", says("loaded ur5"), "switch back"))
        note("lesson step on the robot shown", page.timed(set_up, True, says("lesson: "), "lesson step"))
        note("Restore defaults", page.timed(restore, True, says("settings restored"), "restore"))
        note(f"case load (Case I, the Zebra Zero){again}", page.timed(target["uuid"], case1, says("playing "), "case"))
        page.timed(target["uuid"], drag, says("left case1"), "leave the case")
        note("lesson step after a case (back to the UR5)", page.timed(set_up, True, says("lesson: "), "step"))
        note("CSV export", page.timed(export, True, lambda m: m["type"] == "FileTransferStartDownload", "export"))
    page.client.close()
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="one repeat (a smoke run)")
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats
    server = Child([sys.executable, "-m", "app.cli", "--port", "0", "--scenario", "drag"], "the demo server")
    try:
        port = int(server.wait_for(r"open http://127\.0\.0\.1:(\d+)", timeout=180).group(1))
        times = measure(Page(port), repeats, server)
    finally:
        server.stop()
    print(f"| action ({repeats} repeat{'s' if repeats > 1 else ''}) | median, s | max, s |\n|---|---|---|")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.2f} | {max(values):.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
