"""Screenshots of the control panel (docs/figures/ux_*.png), at 1280 x 720 in headless Chromium: a typed Γ (1),
pinv as the main method with its ghosts (2) and the controls that do not apply greyed out (3), the page as it
opens (6).

    python docs/make_ux_screenshots.py --tag after [--out docs/figures]

Starts the demo in-process on the UR5, drives it through the runner (main method pinv, a Γ typed in, ...)
and saves one small PNG (palette, < 200 kB) per item: ``ux_<item>_<tag>.png``. Run from an older checkout
with ``--tag before`` to get the comparison images (the script only uses the runner's commands).
"""

from __future__ import annotations

import argparse
import io
import time
from pathlib import Path

from screenshot_page import REPO, demo_page  # docs/ is on sys.path when this script runs


def _save(page, path: Path) -> None:
    from PIL import Image

    png = page.screenshot()
    img = Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=160)
    img.save(path, optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} kB)")


def _settle(demo, seconds: float) -> None:
    """Let the runner run ``seconds`` of wall time (the scene and plots reach the page)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        time.sleep(0.1)


def _show(page, text: str) -> None:
    """Open the folder titled ``text`` (if collapsed) and scroll it into view."""
    page.get_by_text(text, exact=True).first.scroll_into_view_if_needed()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tag", required=True, help="before or after")
    parser.add_argument("--out", default=str(REPO / "docs" / "figures"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from app.session import commands as cmd

    with demo_page() as (demo, page):
        run = demo.runner.submit
        # 6: the page as it opens (status line, plots, intro), after a drag through the shoulder.
        run(cmd.SetTargetSource("line through singularity"))
        _settle(demo, 6.0)
        _save(page, out / f"ux_6_{args.tag}.png")
        # 1: Γ = 1e5 typed; the Solver folder in view.
        run(cmd.UpdateParams.of(gamma=1e5))
        _settle(demo, 1.5)
        _show(page, "Solver")
        _settle(demo, 1.0)
        _save(page, out / f"ux_1_{args.tag}.png")
        # 2 and 3: pinv as the main method (the comparison, the controls that do not apply).
        run(cmd.UpdateParams.of(method="pinv", law="composite"))
        _settle(demo, 4.0)
        _show(page, "Solver")
        _settle(demo, 1.0)
        _save(page, out / f"ux_2_{args.tag}.png")
        # 3: no FI and no DLS arm left (ghosts off), position only: what does not apply is greyed out.
        run(cmd.SetGhost("fi", False))  # refused (with a notice) by builds without an FI ghost
        run(cmd.SetGhost("dls", False))
        run(cmd.UpdateParams.of(task="position"))
        _settle(demo, 1.5)
        _show(page, "Solver")
        _settle(demo, 1.0)
        _save(page, out / f"ux_3_{args.tag}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
