"""Load on the browser demo from many raw websocket clients: memory, threads, real time, who falls behind.

Starts the demo in this process (as ``fi-demo`` does) and drives loopback-only websocket clients from a child
process (so their memory is not counted as the server's). Phases: 50 clients join at once and stay
``--hold`` s; clients join and leave at random for ``--churn`` s; the count steps up until the clients
receive frames markedly slower than a lone one; one client stops reading (a stalled tab). Prints a table:
server RSS and threads before/after, download per client, real-time factor (the runner's ``rtf``), frames/s
per client, what the guard refused, how many broadcast frames were encoded once and sent to several clients.

    python benchmarks/load.py            # 30 s hold, 3 min churn, steps to 150 clients
    python benchmarks/load.py --quick    # ~30 s, a smoke run
    python benchmarks/load.py --no-guard # viser without app.guard (the "before" figures)

Linux only (/proc). Bounded: every phase has a fixed duration and at most ``--max-clients`` clients. A client
process that dies, or a join in which no client connects, ends the run with one line saying why.
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
import os
import random
import statistics
import threading
import time
from pathlib import Path
from typing import Any

import bench_support  # benchmarks/ is on sys.path when this script runs
from bench_support import BenchmarkError

REPLY_TIMEOUT = 300.0
"""s: the longest the client process may take to answer one command (a join waits up to 120 s)."""


def start_demo(guard: bool) -> tuple[Any, Any, Any]:
    """Start the demo on 127.0.0.1 and a free port as ``fi-demo`` does; returns ``(server, demo, guard)``.

    The one place that knows how the demo starts (keep it in step with app/server.py ``start``).
    """
    from app import server as app_server

    args = app_server.build_parser().parse_args(["--port", "0", "--scenario", "circle"])
    server, demo = app_server.start(args, guarded=guard)
    return server, demo, demo.guard


def proc_status(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise KeyError(field)


def rss_mb() -> float:
    return proc_status("VmRSS") / 1024.0


def threads() -> int:
    return proc_status("Threads")


# -- the client process --------------------------------------------------------------------------------------


class _Client:
    def __init__(self) -> None:
        self.bytes = 0
        self.frames = 0
        self.ready = asyncio.Event()
        self.task: asyncio.Task | None = None
        self.closed = False
        self.error: str | None = None


async def _run_client(port: int, client: _Client, stall: bool) -> None:
    import websockets.asyncio.client

    from tests.ws_client import CAMERA, SUBPROTOCOL, decode_frame, encode

    try:
        async with websockets.asyncio.client.connect(
            f"ws://127.0.0.1:{port}",
            origin=f"http://127.0.0.1:{port}",
            subprotocols=[SUBPROTOCOL],
            max_size=None,
            max_queue=1 if stall else 16,
            open_timeout=30,
        ) as ws:
            await ws.send(encode(CAMERA))
            if stall:  # a frozen tab: never read again (the library stops reading once its queue is full)
                client.ready.set()
                await asyncio.sleep(3600)
            async for frame in ws:
                client.bytes += len(frame)
                client.frames += 1
                if not client.ready.is_set() and any(m["type"] == "ReplayDoneMessage" for m in decode_frame(frame)):
                    client.ready.set()
    except Exception as exc:  # reported with the join's reply (a refused or dropped client is data, not a crash)
        client.error = f"{type(exc).__name__}: {exc}"
    finally:
        client.closed = True
        client.ready.set()


def client_process(port: int, pipe: Any) -> None:
    """Serve commands from the parent: ``("join", n)``, ``("leave", n)``, ``("rates", seconds)``, ``("stall",)``."""

    async def main() -> None:
        loop = asyncio.get_running_loop()
        clients: list[_Client] = []
        while True:
            command = await loop.run_in_executor(None, pipe.recv)
            if command[0] == "quit":
                break
            if command[0] in ("join", "stall"):
                n, stall = (command[1], False) if command[0] == "join" else (1, True)
                new = [_Client() for _ in range(n)]
                start = time.perf_counter()
                for c in new:
                    c.task = asyncio.create_task(_run_client(port, c, stall))
                try:
                    await asyncio.wait_for(asyncio.gather(*(c.ready.wait() for c in new)), timeout=120)
                except asyncio.TimeoutError:
                    pass
                elapsed = time.perf_counter() - start
                ok = [c for c in new if not c.closed]
                if not stall:
                    clients.extend(new)
                error = next((c.error for c in new if c.error), None)
                pipe.send((elapsed, len(ok), statistics.median([c.bytes for c in new]) if new else 0, error))
            elif command[0] == "leave":
                for c in clients[: command[1]]:
                    c.task.cancel()
                del clients[: command[1]]
                pipe.send(len(clients))
            elif command[0] == "rates":
                before = [c.frames for c in clients]
                await asyncio.sleep(command[1])
                rates = [(c.frames - b) / command[1] for c, b in zip(clients, before, strict=True) if not c.closed]
                pipe.send((rates, sum(c.closed for c in clients)))
        for c in clients:
            c.task.cancel()

    asyncio.run(main())


# -- the measurement ------------------------------------------------------------------------------------------


class Sampler:
    """Samples the runner's real-time factor and the server's RSS every 0.25 s in a thread."""

    def __init__(self, demo: Any):
        self.demo = demo
        self.rtf: list[float] = []
        self.rss_peak = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self) -> None:
        while not self._stop.wait(0.25):
            frame = self.demo.runner.frame
            if frame.rtf > 0:
                self.rtf.append(frame.rtf)
            self.rss_peak = max(self.rss_peak, rss_mb())

    def window(self) -> tuple[list[float], float]:
        """Start a new window; returns the previous window's (rtf samples, peak RSS)."""
        out = (self.rtf, self.rss_peak)
        self.rtf, self.rss_peak = [], rss_mb()
        return out

    def __enter__(self) -> Sampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def fmt_rtf(samples: list[float]) -> str:
    if not samples:
        return "-"
    return f"{statistics.median(samples):.2f} (min {min(samples):.2f})"


def run(args: argparse.Namespace) -> None:
    server, demo, guard = start_demo(guard=not args.no_guard)
    rows: list[tuple[str, str]] = []
    ctx = multiprocessing.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=client_process, args=(server.get_port(), child), daemon=True)
    proc.start()
    child.close()  # the child's end lives in the child only: its death then ends parent.recv()

    def ask(*command: Any) -> Any:
        parent.send(command)
        deadline = time.monotonic() + REPLY_TIMEOUT
        while not parent.poll(0.5):
            if not proc.is_alive():
                raise BenchmarkError(f"the client process died (exit code {proc.exitcode}) during {command[0]!r}")
            if time.monotonic() > deadline:
                raise BenchmarkError(f"the client process did not answer {command[0]!r} within {REPLY_TIMEOUT:g} s")
        try:
            reply = parent.recv()
        except EOFError:
            raise BenchmarkError(f"the client process died (exit code {proc.exitcode}) during {command[0]!r}") from None
        return reply

    try:
        time.sleep(2.0)  # the runner settles
        rss0, threads0 = rss_mb(), threads()
        rows += [("server RSS before clients", f"{rss0:.0f} MB"), ("threads before", str(threads0))]
        rows.append(("load average (1 min) at the start", f"{os.getloadavg()[0]:.1f}"))
        with Sampler(demo) as sampler:
            sampler.window()
            elapsed, ok, download, error = ask("join", args.burst)
            if ok == 0:  # nothing to measure: say why (e.g. the client cannot import what it needs)
                raise BenchmarkError(f"none of {args.burst} clients connected; the first error: {error}")
            rows.append((f"{args.burst} clients join at once", f"{ok} served in {elapsed:.1f} s"))
            rows.append(("download per new client", f"{download / 1e6:.1f} MB"))
            cpu0, wall0 = time.process_time(), time.monotonic()  # this process: the server
            rates, _ = ask("rates", args.hold)
            cpu = (time.process_time() - cpu0) / (time.monotonic() - wall0)
            rtf, peak = sampler.window()
            rows.append((f"hold {args.hold:.0f} s: RTF median (min)", fmt_rtf(rtf)))
            rows.append(("hold: server CPU, % of one core", f"{cpu:.0%}"))
            rows.append(("hold: frames/s per client, median", f"{statistics.median(rates) if rates else 0:.1f}"))
            rows.append(("hold: peak RSS / threads", f"{peak:.0f} MB / {threads()}"))
            ask("leave", args.burst)
            time.sleep(3.0)
            rows.append(("after they left: RSS / threads", f"{rss_mb():.0f} MB / {threads()}"))

            rng = random.Random(0)
            deadline, live, joins = time.monotonic() + args.churn, 0, 0
            while time.monotonic() < deadline:
                n = rng.randint(1, 10)
                if live + n <= args.burst and (live < 10 or rng.random() < 0.5):
                    live, joins = live + ask("join", n)[1], joins + n
                else:
                    live = ask("leave", min(n, live))
                time.sleep(rng.uniform(0.2, 1.0))
            ask("leave", live)
            rtf, peak = sampler.window()
            rows.append((f"churn {args.churn:.0f} s ({joins} joins): RTF median (min)", fmt_rtf(rtf)))
            time.sleep(3.0)
            rows.append(("after churn: RSS / threads", f"{rss_mb():.0f} MB / {threads()}"))

            ask("join", 1)
            lone = statistics.median(ask("rates", 3.0)[0] or [0.0])
            live = 1
            rows.append(("frames/s of a lone client", f"{lone:.1f}"))
            for target in args.steps:
                if target > args.max_clients:
                    break
                elapsed, ok, _, _ = ask("join", target - live)
                live = target
                rates, _ = ask("rates", 5.0)
                rtf, peak = sampler.window()
                median = statistics.median(rates) if rates else 0.0
                share = f"{median / lone:.0%} of lone" if lone else "the lone client got no frames"
                rows.append(
                    (
                        f"{target} clients: frames/s median, RTF, RSS",
                        f"{median:.1f} ({share}), {fmt_rtf(rtf)}, {peak:.0f} MB, {len(rates)} connected",
                    )
                )
            ask("leave", live)
            time.sleep(2.0)
            rss_before_stall = rss_mb()
            ask("stall")
            time.sleep(args.stall)
            stalled_rss = rss_mb()
            rows.append(
                (f"a stalled client for {args.stall:.0f} s: RSS", f"{rss_before_stall:.0f} -> {stalled_rss:.0f} MB")
            )
            time.sleep(2.0)
            rows.append(("final RSS / threads", f"{rss_mb():.0f} MB / {threads()}"))
        if guard is not None:
            rows.append(("guard: refused / dropped", f"{guard.refused} / {guard.dropped}"))
            encoder = guard.encoder  # app.guard.broadcast
            total = max(1, encoder.encoded + encoder.shared)
            rows.append(
                (
                    "broadcast frames encoded / sent again",
                    f"{encoder.encoded} / {encoder.shared} ({encoder.shared / total:.0%} of sends not re-encoded)",
                )
            )
        rows.append(("load average (1 min) at the end", f"{os.getloadavg()[0]:.1f}"))
    finally:
        if proc.is_alive():
            parent.send(("quit",))
            proc.join(10)
        if proc.is_alive():
            proc.terminate()
            proc.join(10)
        demo.stop()
        server.stop()
    width = max(len(k) for k, _ in rows)
    print(f"\nload on fi-demo ({'without' if args.no_guard else 'with'} app.guard)")
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")


def main() -> None:
    bench_support.require("tests.ws_client")  # the raw client and what it needs (websockets, msgspec, zstandard)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short phases and one step (a smoke run, about 30 s)")
    parser.add_argument("--no-guard", action="store_true", help="measure viser without app.guard")
    parser.add_argument("--max-clients", type=int, default=150, help="the step-up stops here (default 150)")
    args = parser.parse_args()
    args.burst = 50
    args.hold, args.churn, args.stall = (3.0, 6.0, 4.0) if args.quick else (30.0, 180.0, 30.0)
    args.steps = (50,) if args.quick else (50, 75, 100, 125, 150)
    run(args)


if __name__ == "__main__":
    raise SystemExit(bench_support.run(main))
