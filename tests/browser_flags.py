"""How every script of this repository starts Debian's headless Chromium (the test, the soak, the screenshot).

Importable without pytest, Playwright or the app: ``from tests.browser_flags import CHROMIUM, CHROMIUM_ARGS``
(or ``import browser_flags`` from inside ``tests/``).
"""

from __future__ import annotations

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's Chromium (never ``playwright install``: nothing is downloaded)."""
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
"""No sandbox (containers), no GPU, and no network traffic of its own (updates, sync, QUIC)."""
ACTION_TIMEOUT_MS = 180_000
"""Deadline of every Playwright action and screenshot, ms: as generous as the tests' polls, so that a loaded
machine (a CI runner beside other jobs) slows the browser tests without failing them. Every page gets it with
``page.set_default_timeout`` right after ``new_page``, and every screenshot gets it explicitly."""
