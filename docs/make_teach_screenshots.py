"""Regenerate ``docs/figures/app_filter_view.png`` and ``docs/figures/app_gain_map.png``.

    python3 docs/make_teach_screenshots.py [--out-dir docs/figures]

Starts the demo in-process on the UR5, opens it in Debian's headless Chromium at 1280 x 720, and

* sets up the lesson "What the filtered inverse filters", step 1 (line through singularity, pinv ghost, the
  filter view open), waits until the weakest direction is filtered out (ρ ≤ 0.1 near the base axis), pauses
  and takes the first shot;
* runs a 12 x 12 gain map (Γ x Λ_p, one period of that trajectory) from the Gain map folder's *Sweep* button
  and, once it is done, takes the second shot with the heat maps in view.

Each PNG is re-encoded with a 128-colour palette to stay under 200 kB.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from screenshot_page import REPO, demo_page  # docs/ is on sys.path when this script runs


def save_small(png: bytes, path: Path) -> None:
    """Write a screenshot as a 128-colour PNG (a fraction of the size of the full-colour one)."""
    import io

    from PIL import Image

    Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=128).save(path, optimize=True)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} kB)")


def wait(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise SystemExit(f"timed out waiting for {what}")


def look_across_the_arrow(demo) -> None:
    """Point every browser's camera at the controlled point from the side of the weakest direction's arrow,
    so that the arrow is seen at full length (not end-on, not behind the target's gizmo)."""
    import numpy as np

    frame = demo.runner.frame
    f = frame.filter
    d = f.arrow_vector / max(np.linalg.norm(f.arrow_vector), 1e-9)
    side = np.cross(d, [0.0, 0.0, 1.0])
    side = side / max(np.linalg.norm(side), 1e-9)
    reach = frame.robot.geometry.reach
    look_at = f.arrow_start + 0.5 * f.arrow_vector
    position = look_at + 0.8 * reach * side + 0.3 * reach * np.array([0.0, 0.0, 1.0])
    for client in demo.server.get_clients().values():
        client.camera.position = tuple(position)
        client.camera.look_at = tuple(look_at)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", default=str(REPO / "docs" / "figures"))
    parser.add_argument("--only-filter-view", action="store_true", help="the first shot only (no sweep)")
    args = parser.parse_args()
    out = Path(args.out_dir)

    from app.session import teach_commands as tc
    from app.session.commands import SetPlaying

    with demo_page() as (demo, page):
        runner = demo.runner

        runner.submit(tc.SelectLesson("filtering", 0))
        runner.submit(tc.SetUpLessonStep())

        def filtered() -> bool:
            f = runner.frame.filter
            return f is not None and runner.frame.t > 1.0 and f.fi_fraction[f.weakest] <= 0.1

        wait(filtered, 120, "the weakest direction to be filtered out")
        runner.submit(SetPlaying(False))
        page.get_by_text("the FI is not inverting it").first.wait_for(timeout=20_000)
        look_across_the_arrow(demo)
        time.sleep(1.0)  # the paused frame's plots and arrow reach the page
        save_small(page.screenshot(), out / "app_filter_view.png")

        if args.only_filter_view:
            return 0
        runner.submit(SetPlaying(True))
        page.get_by_text("Gain map", exact=True).first.click()
        page.get_by_role("button", name="Sweep", exact=True).click()
        page.get_by_text("Done:").first.wait_for(timeout=300_000)
        image = page.locator("img[src^='blob:']").first
        image.wait_for(timeout=30_000)
        image.scroll_into_view_if_needed()
        time.sleep(1.0)
        save_small(page.screenshot(), out / "app_gain_map.png")
        print(runner.frame.sweep.message)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
