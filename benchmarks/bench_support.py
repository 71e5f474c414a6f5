"""What the benchmark scripts share: the repository on the path, one-line failures, child processes watched.

Every script runs from the repository root as ``python benchmarks/x.py [--quick]``, with fi-demo installed
or not (this folder's parent goes first on ``sys.path``, so the tree the script sits in is the one
measured). A script that cannot run says why in one line, ``x.py: error: ...``, exit status 2; a child
process that dies or goes silent ends the run with its exit code and last output, never a wait forever.
"""

from __future__ import annotations

import asyncio
import importlib
import os
import queue
import re
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

EXIT_USAGE = 2


class BenchmarkError(Exception):
    """The measurement cannot go on (a missing tool, a child that died): printed as one line."""


def fail(message: str) -> NoReturn:
    """Print ``<script>: error: message`` on stderr and exit with status 2."""
    print(f"{Path(sys.argv[0]).name}: error: {message}", file=sys.stderr)
    raise SystemExit(EXIT_USAGE)


def require(*modules: str, hint: str = 'pip install -e ".[test]"') -> None:
    """Import each module now, so that a missing one fails the script at once, in one line."""
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            fail(f"needs the Python module {name!r} ({exc}); install it: {hint}")


def run(main: Callable[[], int | None]) -> int:
    """``main()``, with a :class:`BenchmarkError` turned into one line and exit status 2."""
    try:
        return main() or 0
    except BenchmarkError as exc:
        fail(str(exc))


class Child:
    """A child process whose combined output a thread reads line by line (kept: the last 20 lines).

    Args:
        cmd: The command; run in the repository root, with this interpreter's path settings.
        name: What to call it in messages, e.g. "the demo server".
    """

    def __init__(self, cmd: Sequence[str], name: str, env: dict[str, str] | None = None) -> None:
        self.name = name
        self.proc = subprocess.Popen(
            list(cmd), cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.tail: deque[str] = deque(maxlen=20)
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.tail.append(line.rstrip())
            self._lines.put(line)
        self._lines.put(None)  # end of output: the child exited or closed it

    def _died(self, waiting_for: str) -> BenchmarkError:
        code = self.proc.wait(5) if self.proc.poll() is None else self.proc.returncode
        last = next((line for line in reversed(self.tail) if line.strip()), "no output")
        return BenchmarkError(f"{self.name} exited with code {code} {waiting_for}; its last line: {last}")

    def wait_for(self, pattern: str, timeout: float) -> re.Match[str]:
        """The first line of output matching ``pattern`` (a regular expression), within ``timeout`` s.

        Raises:
            BenchmarkError: the child exited first, or printed no such line in time (it is then killed).
        """
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.stop()
                raise BenchmarkError(f"{self.name} printed no line matching {pattern!r} within {timeout:g} s")
            try:
                line = self._lines.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                continue
            if line is None:
                raise self._died(f"before printing {pattern!r}")
            match = re.search(pattern, line)
            if match:
                return match

    def check_alive(self) -> None:
        """Raise :class:`BenchmarkError` if the child has exited."""
        if self.proc.poll() is not None:
            raise self._died("during the measurement")

    def stop(self) -> None:
        """Terminate the child (kill it after 10 s) and reap it."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (and its threads), s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Watchers:
    """``count`` registered raw websocket clients on their own asyncio loop thread, reading everything."""

    def __init__(self, port: int, count: int) -> None:
        self.port, self.count = port, count
        self.ready = threading.Event()
        self.error: str | None = None
        self.frames = 0
        self._loop = asyncio.new_event_loop()
        self._stop = asyncio.Event()  # bound to the loop that first waits on it (Python >= 3.10)
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)

    async def _client(self, served: list[int]) -> None:
        import websockets.asyncio.client

        from tests.ws_client import CAMERA, SUBPROTOCOL, decode_frame, encode

        url, origin = f"ws://127.0.0.1:{self.port}", f"http://127.0.0.1:{self.port}"
        try:
            async with websockets.asyncio.client.connect(
                url, origin=origin, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=60
            ) as ws:
                await ws.send(encode(CAMERA))
                async for frame in ws:
                    self.frames += 1
                    if any(m["type"] == "ReplayDoneMessage" for m in decode_frame(frame)):
                        served.append(1)
                        if len(served) == self.count:
                            self.ready.set()
        except Exception as exc:  # reported by wait(): a refused client is a failed run, said in one line
            self.error = f"{type(exc).__name__}: {exc}"
            self.ready.set()

    async def _main(self) -> None:
        served: list[int] = []
        tasks = [asyncio.create_task(self._client(served)) for _ in range(self.count)]
        await self._stop.wait()
        for task in tasks:  # closed before the loop stops: no task is left pending
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    def __enter__(self) -> Watchers:
        self._thread.start()
        self._done = asyncio.run_coroutine_threadsafe(self._main(), self._loop)
        if self.count == 0:
            self.ready.set()
        return self

    def wait(self, timeout: float) -> None:
        if not self.ready.wait(timeout) or self.error is not None:
            raise BenchmarkError(f"the clients were not served within {timeout:.0f} s: {self.error or 'no reply'}")

    def __exit__(self, *exc: object) -> None:
        self._loop.call_soon_threadsafe(self._stop.set)
        self._done.result(timeout=30)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)
