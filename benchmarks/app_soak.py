"""Soak test of the browser demo: real time, CPU and memory with a real browser attached.

Starts ``fi-demo`` (a separate process) on one robot with a moving target, attaches Debian's headless
Chromium through Playwright, and every ``--every`` seconds prints the real-time factor shown in the page,
the server process's CPU use (% of one core, from /proc) and its resident memory. At the end it prints the
RTF range, the mean CPU and the RSS at start and end.

    python benchmarks/app_soak.py --robot ur5 --minutes 10
    python benchmarks/app_soak.py --robot panda --minutes 2 --ghosts none
    python benchmarks/app_soak.py --robot ur5 --minutes 3 --every 5 --sweep   # RTF while gain maps run
    python benchmarks/app_soak.py --quick      # 15 s, a sample every 5 s (a smoke run)

With ``--sweep`` the script presses the Gain map folder's *Sweep* button in the page (12 x 12 cells of one
period of the trajectory, the default) and presses it again whenever a sweep is done, so that a sweep's worker
process runs during the whole measurement; each sample says whether a sweep was running.

Linux only (/proc). Never downloads anything: the browser is /usr/bin/chromium (a missing one, or a missing
Playwright, ends the script at once with one line, as does a server that exits or prints no URL).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import time
from pathlib import Path

from bench_support import REPO, Child, fail, require, run  # benchmarks/ is on sys.path when this script runs

from tests.browser_flags import CHROMIUM, CHROMIUM_ARGS  # one list for every script (the repository is on the path)

RTF_PATTERN = re.compile(r"RTF (\d+\.\d+) \(target")
COST_PATTERN = re.compile(r"(\d+) µs per step")


def descendants(pid: int) -> list[int]:
    """Every process whose parent chain leads to ``pid`` (our Playwright driver and its Chromium)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def browser_cpu_seconds(exclude: int) -> float:
    """CPU time of our browser: every descendant of this process but the server, s (software WebGL is not free)."""
    total = 0.0
    for pid in descendants(os.getpid()):
        if pid != exclude:
            try:
                total += cpu_seconds(pid)
            except (OSError, IndexError):
                continue
    return total


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, s (/proc/PID/stat fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mib(pid: int) -> float:
    """Resident set size of a process, MiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def start_server(args: argparse.Namespace) -> tuple[Child, str]:
    cmd = [sys.executable, "-m", "app.cli", "--robot", args.robot, "--port", "0", "--ghosts", args.ghosts]
    if args.scenario != "drag":
        cmd += ["--scenario", args.scenario]
    server = Child(cmd, "the demo server")
    return server, server.wait_for(r"open (http://\S+)", timeout=180).group(1)


def dismiss_notices(page) -> None:
    """Close the browser's notifications (e.g. "Software WebGL rendering detected"), if any."""
    buttons = page.locator(".mantine-Notification-closeButton")
    for i in range(buttons.count()):
        buttons.nth(i).click()


def keep_sweeping(page, sweeps: list[int]) -> None:
    """Press *Sweep* unless a sweep is running (the button is disabled while one runs)."""
    button = page.get_by_role("button", name="Sweep", exact=True)
    if button.is_enabled():
        button.click()
        sweeps[0] += 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ur5")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--every", type=float, default=30.0, help="seconds between samples")
    parser.add_argument("--scenario", default="line through singularity", help="target source ('drag' = static)")
    parser.add_argument("--ghosts", default="dls,pinv")
    parser.add_argument("--sweep", action="store_true", help="keep a 12 x 12 gain map running")
    parser.add_argument("--quick", action="store_true", help="15 s, a sample every 5 s (a smoke run)")
    args = parser.parse_args(argv)
    if args.quick:
        args.minutes, args.every = 0.25, 5.0
    if not Path(CHROMIUM).exists():
        fail(f"{CHROMIUM} not found: install Debian's chromium (sudo apt-get install -y chromium)")
    require("playwright.sync_api")
    from playwright.sync_api import sync_playwright

    server, url = start_server(args)
    proc = server.proc
    samples: list[tuple[float, float, float, float | None, bool]] = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(120_000)  # ms, every action: a loaded machine renders slowly
            page.goto(url)
            page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=120_000)
            time.sleep(5.0)  # let the page settle (meshes, first plots)
            sweeps = [0]
            if args.sweep:
                dismiss_notices(page)  # the software-WebGL notice covers the bottom of the controls
                page.get_by_text("Gain map", exact=True).first.click()
                keep_sweeping(page, sweeps)
            t0 = time.time()
            cpu0, wall0, chrome0 = cpu_seconds(proc.pid), time.time(), browser_cpu_seconds(proc.pid)
            rss0 = rss_mib(proc.pid)
            print(f"robot {args.robot}, ghosts {args.ghosts}, scenario {args.scenario!r}, {url}")
            print(f"{'t [s]':>7} {'RTF':>6} {'CPU %':>7} {'RSS MiB':>8} {'step us':>8} {'browser CPU %':>14}")
            print(f"{0.0:7.0f} {'-':>6} {'-':>7} {rss0:8.1f}", flush=True)
            while time.time() - t0 < args.minutes * 60:
                time.sleep(min(args.every, max(0.0, args.minutes * 60 - (time.time() - t0))))
                server.check_alive()
                cpu1, wall1, chrome1 = cpu_seconds(proc.pid), time.time(), browser_cpu_seconds(proc.pid)
                cpu = 100.0 * (cpu1 - cpu0) / (wall1 - wall0)
                chrome = 100.0 * (chrome1 - chrome0) / (wall1 - wall0)
                cpu0, wall0, chrome0 = cpu1, wall1, chrome1
                text = page.inner_text("body")
                match = RTF_PATTERN.search(text)
                rtf = float(match.group(1)) if match else None
                cost = COST_PATTERN.search(text)
                rss = rss_mib(proc.pid)
                sweeping = "Sweeping:" in text
                if args.sweep:
                    keep_sweeping(page, sweeps)
                samples.append((wall1 - t0, cpu, rss, rtf, sweeping))
                shown = rtf if rtf is not None else float("nan")
                step = cost.group(1) if cost else "-"
                mark = f" {'sweeping' if sweeping else 'idle':>9}" if args.sweep else ""
                print(
                    f"{wall1 - t0:7.0f} {shown:6.2f} {cpu:7.1f} {rss:8.1f} {step:>8} {chrome:14.0f}{mark}", flush=True
                )
            if not args.quick:  # a smoke run leaves nothing behind
                shot = REPO / "test-output" / f"soak_{args.robot}.png"
                shot.parent.mkdir(exist_ok=True)
                page.screenshot(path=str(shot))
            browser.close()
    finally:
        server.stop()
    rtfs = [s[3] for s in samples if s[3] is not None]
    cpus = [s[1] for s in samples]
    load = Path("/proc/loadavg").read_text().split()[:3]
    if args.sweep:
        during = [s[3] for s in samples if s[3] is not None and s[4]]
        mean = statistics.fmean(during) if during else float("nan")
        print(
            f"during a sweep ({sweeps[0]} started, {len(during)} samples): "
            f"RTF min {min(during, default=float('nan')):.2f} mean {mean:.2f}"
        )
    print(
        f"summary {args.robot}: {args.minutes:g} min (load average {' '.join(load)} on {os.cpu_count()} CPUs), "
        f"RTF min {min(rtfs, default=float('nan')):.2f} "
        f"mean {statistics.fmean(rtfs) if rtfs else float('nan'):.2f}, CPU mean {statistics.fmean(cpus):.0f} % "
        f"of one core (max {max(cpus):.0f} %), RSS {rss0:.0f} MiB at start -> {samples[-1][2]:.0f} MiB at end"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
