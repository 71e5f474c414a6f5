"""Classroom capacity: N students, each in their own seat of ``fi-demo --classroom``, all moving at once.

    python benchmarks/classroom.py [--students 1,2,4] [--seconds 20] [--ghosts LIST] [--quick]

Starts ``python -m app.cli --classroom --scenario "line through singularity"`` (the UR5, both ghosts on:
three arms per seat; ``--ghosts none``: one) in its own process. For each N, N raw websocket students in
another process (this script with ``--as-students``: what a page sends, answering the server's request
for a stored seat token) each take a seat and type their own Γ. Over ``--seconds`` of wall time it reads,
per student, the status panel's RTF and cost per step (the session's own numbers) and counts the scene
frames the student received; from the server process, its CPU time and its RSS (per seat: the growth over
the server before any student, divided by N). Prints one table. Each seat runs its own simulation thread
in this version of the classroom (issue 19: stepping the seats of one robot in one batch comes next), so
the table says where the simulations stop keeping up with real time on this machine.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import statistics
import sys
import time
from pathlib import Path

from bench_support import BenchmarkError, Child, cpu_seconds, run  # benchmarks/ is on sys.path when run

SCENARIO = "line through singularity"
RTF = re.compile(r"RTF (\d+\.\d+)")
STEP_COST = re.compile(r"(\d+) µs per step of (\d+) arms")


def rss_mib(pid: int) -> float:
    """Resident memory of a process, MiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise BenchmarkError(f"no VmRSS for process {pid}")


# ---------------------------------------------------------------------- the students' process
async def _student(port: int, index: int, seconds: float, seated: asyncio.Event, count: list, out: list) -> None:
    import websockets.asyncio.client

    from tests.ws_client import CAMERA, SUBPROTOCOL, decode_frame, encode

    url, origin = f"ws://127.0.0.1:{port}", f"http://127.0.0.1:{port}"
    rtf: list[float] = []
    cost: list[float] = []
    frames, gamma_box, start = 0, None, None
    async with websockets.asyncio.client.connect(
        url, origin=origin, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=120
    ) as ws:
        await ws.send(encode(CAMERA))
        while True:
            now = time.monotonic()
            if start is not None and now - start >= seconds:
                break
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except TimeoutError:
                continue
            if not isinstance(frame, bytes):
                continue
            messages = decode_frame(frame)
            if start is not None and any(m["type"].startswith("Set") for m in messages):
                frames += 1
            for m in messages:
                kind = m["type"]
                if kind == "LocalStorageGetItemRequestMessage":
                    reply = {"type": "LocalStorageGetItemResponseMessage", "request_uuid": m["request_uuid"],
                             "value": None, "error": None}  # fmt: skip
                    await ws.send(encode(reply))
                elif kind == "GuiTextMessage" and m["props"].get("label") == "Γ =" and gamma_box is None:
                    gamma_box = m["uuid"]
                    value = f"{1e4 * (1.0 + 0.05 * index):.4g}"  # each student their own Γ
                    await ws.send(encode({"type": "GuiUpdateMessage", "uuid": gamma_box, "updates": {"value": value}}))
                    count.append(index)
                    if len(count) == out[0]:
                        seated.set()
                elif kind == "GuiUpdateMessage" and "_markdown" in m["updates"] and start is not None:
                    text = m["updates"]["_markdown"]
                    if (r := RTF.search(text)) is not None:
                        rtf.append(float(r.group(1)))
                    if (c := STEP_COST.search(text)) is not None:
                        cost.append(float(c.group(1)) / float(c.group(2)))
            if start is None and seated.is_set():
                start = time.monotonic()
    out.append({"student": index, "rtf": rtf, "cost_per_arm_us": cost, "frames_per_s": frames / seconds})


async def _students(port: int, count: int, seconds: float) -> list:
    seated, joined, out = asyncio.Event(), [], [count]

    async def announce() -> None:  # the measuring process starts its CPU window on this line
        await seated.wait()
        print("students: seated", flush=True)

    await asyncio.wait_for(
        asyncio.gather(announce(), *(_student(port, i, seconds, seated, joined, out) for i in range(count))),
        timeout=seconds + 600,
    )
    return out[1:]


def as_students(port: int, count: int, seconds: float) -> None:
    """This process's job with ``--as-students``: one JSON line of the students' readings."""
    print("students: " + json.dumps(asyncio.run(_students(port, count, seconds))), flush=True)


# ---------------------------------------------------------------------- the measuring process
def measure(server: Child, port: int, count: int, seconds: float, base_rss: float) -> list[str]:
    """One table row: N students against the running classroom server."""
    pid = server.proc.pid
    students = Child(
        [sys.executable, __file__, "--as-students", str(port), str(count), str(seconds)], "the students' process"
    )
    try:
        students.wait_for(r"^students: seated", 600)  # every view built: the window starts
        cpu0, t0 = cpu_seconds(pid), time.monotonic()
        line = students.wait_for(r"^students: (\[.*)$", seconds + 120)
        wall = time.monotonic() - t0
        server.check_alive()
        cpu, rss = (cpu_seconds(pid) - cpu0) / wall, rss_mib(pid)
    finally:
        students.stop()
    readings = json.loads(line.group(1))
    rtf = sorted(r for s in readings for r in s["rtf"])
    cost = [c for s in readings for c in s["cost_per_arm_us"]]
    fps = [s["frames_per_s"] for s in readings]
    if not rtf:
        raise BenchmarkError(f"no RTF was read from {count} students' status panels")
    return [
        str(count),
        f"{statistics.median(rtf):.2f}",
        f"{rtf[int(0.05 * (len(rtf) - 1))]:.2f}",
        f"{100.0 * cpu:.0f} %",
        f"{(rss - base_rss) / count:.1f}",
        f"{statistics.median(fps):.1f}",
        f"{statistics.median(cost):.0f}" if cost else "-",
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", default="1,2,4", help="comma list of student counts (default 1,2,4)")
    parser.add_argument("--seconds", type=float, default=20.0, help="measurement window per count, s (default 20)")
    parser.add_argument("--ghosts", default="fi,dls,pinv", help="the server's --ghosts (default: both ghosts on)")
    parser.add_argument("--quick", action="store_true", help="1 and 2 students, 5 s each (a smoke run)")
    parser.add_argument("--as-students", nargs=3, metavar=("PORT", "N", "SECONDS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.as_students:
        port, count, seconds = args.as_students
        as_students(int(port), int(count), float(seconds))
        return 0
    counts = [1, 2] if args.quick else [int(n) for n in args.students.split(",")]
    seconds = 5.0 if args.quick else args.seconds
    rows = []
    for count in counts:  # a fresh server per count: every seat starts from the same state
        server = Child(
            [sys.executable, "-m", "app.cli", "--classroom", "--port", "0", "--students", str(max(counts)),
             "--scenario", SCENARIO, "--ghosts", args.ghosts],
            "the classroom server",
        )  # fmt: skip
        try:
            port = int(server.wait_for(r"open http://127\.0\.0\.1:(\d+)", 120).group(1))
            rows.append(measure(server, port, count, seconds, rss_mib(server.proc.pid)))
        finally:
            server.stop()
    header = ["students", "RTF median", "RTF p5", "server CPU", "MiB per seat", "frames/s per student",
              "µs per arm-step"]  # fmt: skip
    arms = "FI main arm" + ("" if args.ghosts == "none" else f", ghosts {args.ghosts}")
    print(f"classroom, UR5 ({arms}), {SCENARIO!r}, {seconds:.0f} s per row")
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print("| " + " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print("| " + " | ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
