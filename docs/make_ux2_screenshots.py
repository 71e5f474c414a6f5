"""Screenshots of issue 22's items 1-4 and 7 (docs/figures/ux2/<item>_<tag>.png), at 1280 x 800 in Chromium.

    python docs/make_ux2_screenshots.py --tag after
    PYTHONPATH=/work/main python docs/make_ux2_screenshots.py --tag before   # another checkout's app

Starts the demo in-process (the ``app`` on ``sys.path`` first: this checkout's unless PYTHONPATH names
another) and drives it through the runner's commands, which both versions have, then saves one small PNG
per item: 1 the plots after Lessons -> Case IV -> Set up; 2 the plots after that step and a robot switch;
3a Task -> Target -> case1, 3b lesson 1 step 2 (the arrow), 3c the preset "shoulder singular"; 4 the first
screen 20 s after opening; 7 the status panel with a warning and a rejected value.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
for extra in reversed(os.environ.get("PYTHONPATH", "").split(os.pathsep)):  # another checkout's app first
    if extra:
        sys.path.insert(0, extra)

from screenshot_page import demo_page  # noqa: E402  (docs/ is on sys.path when this script runs)

TIMEOUT_MS = 120_000


def _save(page, path: Path) -> None:
    from PIL import Image

    png = page.screenshot(timeout=TIMEOUT_MS)
    Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=160).save(path, optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} kB)")


def _settle(demo, seconds: float, timeout: float = 180.0) -> None:
    """Wait until nothing loads, then ``seconds`` more of wall time (the page draws what changed)."""
    deadline = time.monotonic() + timeout
    while demo.runner.frame.loading is not None and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(seconds)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tag", required=True, help="before or after")
    parser.add_argument("--out", default=str(REPO / "docs" / "figures" / "ux2"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from app import server
    from app.session import commands as cmd
    from app.session import teach_commands as tc

    print("app from", server.__file__)
    # (item, commands, seconds to settle), in order on one page each
    first_screen = [  # as a newcomer starts it (no option)
        ("4", (), 20.0),  # 20 s after opening
        (None, (cmd.SetTargetSource("line through singularity"),), 6.0),  # the warning, both ghosts...
        ("7", (cmd.UpdateParams.of(lambda_p=1e9),), 2.0),  # ...and a rejected value
    ]
    walk = [
        (None, (), 3.0),
        ("3a", (cmd.SetTargetSource("case1"),), 6.0),  # Task -> Target -> case1
        ("1", (tc.SelectLesson("paper", 3), tc.SetUpLessonStep()), 8.0),  # Case IV's commanded speed chart
        ("2", (cmd.SwitchRobot("ur5"),), 8.0),  # then a robot switch: which charts come back
        ("3b", (tc.SelectLesson("singularity", 1), tc.SetUpLessonStep()), 6.0),  # the tool's arrow
        ("3c", (cmd.ApplyPreset("shoulder singular"),), 6.0),
    ]
    for argv, steps in (((), first_screen), (("--scenario", "drag"), walk)):
        with demo_page(1280, 800, argv) as (demo, page):
            for item, commands, seconds in steps:
                for command in commands:
                    demo.runner.submit(command)
                _settle(demo, seconds)
                if item is not None:
                    _save(page, out / f"{item}_{args.tag}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
