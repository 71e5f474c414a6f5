"""``fi-demo [--robot NAME | --urdf PATH [--ee LINK]] [--host H] [--port P] [--scenario NAME]``.

Starts the browser demo and prints the URL to open. Ctrl-C stops the server and both threads cleanly. A
busy port, an unknown robot or a bad URDF prints one line on stderr and exits with status 2 (no traceback).
"""

from __future__ import annotations

import argparse
import errno
import logging
import signal
import socket
import sys
import threading
from collections.abc import Sequence
from typing import Any

from fi_core import FiError

DEFAULT_ROBOT = "ur5"
"""A 6-DoF arm whose shoulder, elbow and wrist singularities are all easy to reach by dragging."""
EXIT_USAGE = 2


class DemoError(FiError, RuntimeError):
    """The demo could not start (busy port, bad robot or URDF); the message is shown as one line."""


def build_parser() -> argparse.ArgumentParser:
    import robots
    from app.session import targets

    parser = argparse.ArgumentParser(
        prog="fi-demo",
        description=(
            "Interactive Filtered Inverse (FI) kinematics in the browser: drag a target through singularities "
            "and tune the gains live. Other commands: 'fi-demo robots' lists the bundled robots, "
            "'fi-demo reproduce CASE' regenerates the paper's figures."
        ),
        epilog=(
            "By default the demo is only reachable from this machine (127.0.0.1). To share it on your network "
            "(e.g. a classroom), pass --host 0.0.0.0 and open http://<this machine's address>:PORT from "
            "another device; anyone who can reach that port can then drive the demo."
        ),
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help=f"bundled robot: {', '.join(robots.available())} (default: {DEFAULT_ROBOT})",
    )
    group.add_argument("--urdf", default=None, metavar="PATH", help="load your own URDF file instead")
    parser.add_argument("--ee", default=None, metavar="LINK", help="end-effector link of --urdf (default: last link)")
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; 0.0.0.0 shares it)"
    )
    parser.add_argument("--port", type=int, default=8080, help="port to listen on (default 8080; 0 picks a free one)")
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="NAME",
        help="start with this target instead of dragging: "
        + ", ".join(repr(t) for t in targets.TRAJECTORIES)
        + " or one of the paper's cases (case1 .. case4)",
    )
    parser.add_argument(
        "--ghosts",
        default="dls,pinv",
        metavar="LIST",
        help="comparison arms shown at start: 'dls,pinv' (default), 'dls', 'pinv' or 'none'",
    )
    return parser


def check_port_free(host: str, port: int) -> None:
    """Raise :class:`DemoError` if ``host:port`` cannot be listened on (viser would silently take the next one)."""
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        # Same option as the server's own listener, so a port in TIME_WAIT is not reported as busy.
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise DemoError(f"port {port} on {host} is already in use (choose another one with --port)") from None
            raise DemoError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None


def parse_ghosts(text: str) -> tuple[str, ...]:
    from app.session.arms import GHOST_METHODS

    if text.strip() == "none":
        return ()
    names = tuple(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))
    for name in names:
        if name not in GHOST_METHODS:
            raise DemoError(f"invalid --ghosts {text!r}: expected 'none' or a comma list of {', '.join(GHOST_METHODS)}")
    return names


def urls(host: str, port: int) -> list[str]:
    """The URLs to print: the one to click, plus this machine's name when shared on a network."""
    if host in ("0.0.0.0", "::", ""):
        return [f"http://127.0.0.1:{port}", f"http://{socket.gethostname()}:{port}"]
    shown = f"[{host}]" if ":" in host else host
    return [f"http://{shown}:{port}"]


def start(args: argparse.Namespace) -> tuple[Any, Any]:
    """Load the robot, check the port, build the server and the demo; returns ``(server, demo)`` (started).

    Raises:
        DemoError: bad robot or URDF, busy port, bad options.
    """
    import robots
    from app.demo import Demo
    from app.session.commands import SetTargetSource
    from app.session.runner import Runner

    if args.ee is not None and args.urdf is None:
        raise DemoError("--ee needs --urdf (bundled robots have their end-effector set)")
    source = (args.urdf, args.ee) if args.urdf is not None else (args.robot or DEFAULT_ROBOT, None)
    try:
        model = robots.load(source[0], ee_link=source[1])
    except FiError as exc:
        raise DemoError(str(exc)) from None
    except (OSError, ValueError) as exc:  # e.g. an unreadable or malformed file
        raise DemoError(f"cannot load {source[0]!r}: {exc}") from None
    ghosts = parse_ghosts(args.ghosts)
    runner = Runner(model, ghosts=ghosts, model_source=source)
    if args.scenario is not None:
        if args.scenario not in runner.target_sources:
            raise DemoError(
                f"invalid --scenario {args.scenario!r}: expected one of " + ", ".join(map(repr, runner.target_sources))
            )
        runner.submit(SetTargetSource(args.scenario))
        runner.process_pending()
    check_port_free(args.host, args.port)

    import viser

    server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    if args.port != 0 and server.get_port() != args.port:  # lost a race for the port
        server.stop()
        raise DemoError(f"port {args.port} on {args.host} is already in use (choose another one with --port)")
    choices: dict[str, tuple[str, str | None]] = {name: (name, None) for name in robots.available()}
    if args.urdf is not None:
        choices = {f"{model.name} (your URDF)": source, **choices}
    server.gui.set_panel_label("fi-demo")
    demo = Demo(server, runner, choices)
    demo.start()
    return server, demo


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo until Ctrl-C; returns the exit status."""
    logging.basicConfig(level=logging.WARNING, format="fi-demo: %(levelname)s: %(message)s")
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        server, demo = start(args)
    except DemoError as exc:
        print(f"fi-demo: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set()) if _main_thread() else None
    for url in urls(args.host, server.get_port()):
        print(f"fi-demo: {demo.runner.model.name} running, open {url}", flush=True)
    print("fi-demo: press Ctrl-C to stop", flush=True)
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        # A second Ctrl-C while shutting down must not end in a traceback: ignore it until we are done.
        sigint = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            demo.stop()
            server.stop()
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
            if sigint is not None:
                signal.signal(signal.SIGINT, sigint)
    print("fi-demo: stopped", flush=True)
    return 0


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()
