"""What the benchmark scripts share: the repository on the path, one-line failures, child processes watched.

Every script runs from the repository root as ``python benchmarks/x.py [--quick]``, with fi-demo installed
or not (this folder's parent goes first on ``sys.path``, so the tree the script sits in is the one
measured). A script that cannot run says why in one line, ``x.py: error: ...``, exit status 2; a child
process that dies or goes silent ends the run with its exit code and last output, never a wait forever.
"""

from __future__ import annotations

import importlib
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
