"""``fi-demo [--robot NAME | --urdf PATH [--ee LINK]] [--host H] [--port P] [--allow-origin O] [--scenario NAME |
--scenario-file FILE]``.

Starts the browser demo and prints the URL to open. Ctrl-C stops the server and both threads cleanly. A
bad option (a port out of range, a host that is not an address of this machine, an unknown robot, a bad
URDF, a busy port) prints one line on stderr and exits with status 2 (no traceback, no usage dump), before
the server starts.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import io
import logging
import socket
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from app import cli_args
from app.stop_signals import StopSignals
from fi_core import FiError

DEFAULT_STUDENTS = 8
"""Default --students: seats that move at once share one process, so past about two of them the simulations
slow down (docs/app.md, "Classroom mode")."""
DEFAULT_ROBOT = "ur5"
"""A 6-DoF arm whose shoulder, elbow and wrist singularities are all easy to reach by dragging."""
EXIT_USAGE = cli_args.EXIT_USAGE


class DemoError(FiError, RuntimeError):
    """The demo could not start (busy port, bad robot or URDF); the message is shown as one line."""


def build_parser() -> argparse.ArgumentParser:
    import robots
    from app import trajectories

    parser = cli_args.OneLineArgumentParser(
        prog="fi-demo",
        description=(
            "Interactive Filtered Inverse (FI) kinematics in the browser: drag a target through singularities "
            "and tune the gains live. Other commands: 'fi-demo robots' lists the bundled robots, "
            "'fi-demo reproduce CASE' regenerates the paper's figures, 'fi-demo sweep' maps a scenario's "
            "tracking over a grid of two gains, 'fi-demo atlas' maps the singularities over two joints, "
            "'fi-demo replay FILE' plays a recording back (each has --help)."
        ),
        epilog=(
            "By default the demo is only reachable from this machine (127.0.0.1). To share it on your network "
            "(e.g. a classroom), pass --host 0.0.0.0 and open http://<this machine's address>:PORT from "
            "another device; anyone who can reach that port can then drive the demo. The browser page is accepted "
            "only from the address it is served at; --allow-origin adds another (e.g. a proxy's)."
        ),
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help=f"bundled robot: {', '.join(robots.available())} (default: {DEFAULT_ROBOT})",
    )
    group.add_argument(
        "--urdf",
        default=None,
        metavar="PATH",
        help=f"load your own URDF file instead (at most {robots.MAX_URDF_BYTES // 2**20} MiB, "
        f"{robots.MAX_JOINTS} joints, {robots.MAX_CHAIN_JOINTS} on the chain to the end effector)",
    )
    parser.add_argument(
        "--ee", default=None, metavar="LINK", help="end-effector link of --urdf (default: its tool link or last link)"
    )
    parser.add_argument(
        "--host",
        type=cli_args.host,
        default="127.0.0.1",
        help="address of this machine to listen on (default 127.0.0.1; 0.0.0.0 shares it on every interface)",
    )
    parser.add_argument(
        "--port", type=cli_args.port, default=8080, help="port to listen on, 0-65535 (default 8080; 0 picks a free one)"
    )
    parser.add_argument(
        "--allow-origin",
        dest="allowed_origins",
        action="append",
        type=cli_args.origin,
        default=None,
        metavar="ORIGIN",
        help="also accept the browser page from ORIGIN, e.g. http://192.168.1.5:8080 (http or https, host, "
        "optional port, no path); repeatable",
    )
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="NAME",
        help="start with this target: 'drag', "
        + ", ".join(repr(t) for t in trajectories.TRAJECTORIES)
        + " or one of the paper's cases (case1 .. case4); without it the first screen plays the line through "
        "a singularity under a caption until you touch anything",
    )
    cluster = parser.add_mutually_exclusive_group()
    for flag, kind, metavar, where in (
        ("--workers", cli_args.workers, "N", "a local Dask cluster of N processes"),
        ("--scheduler", cli_args.scheduler, "ADDRESS", "the Dask cluster at ADDRESS, e.g. tcp://10.0.0.5:8786"),
    ):
        help_ = f"run the Gain map's tiles on {where} (needs the [cluster] extra)"
        cluster.add_argument(flag, type=kind, default=None, metavar=metavar, help=help_)
    parser.add_argument(
        "--scenario-file",
        default=None,
        metavar="FILE",
        help="start from a scenario saved from the demo (Record and scenarios folder): its robot, task, gains, "
        "ghosts, pose, target, obstacle and joint limits",
    )
    _classroom_options(parser)
    parser.add_argument(
        "--ghosts",
        default="fi,dls,pinv",
        metavar="LIST",
        help="comparison arms (ghosts) enabled at start, a comma list of fi, dls, pinv (default: all three; a "
        "ghost of the main arm's own method is never shown) or 'none'",
    )
    return parser


def _classroom_options(parser: argparse.ArgumentParser) -> None:
    """``--classroom`` and ``--students`` (app.classroom)."""
    parser.add_argument(
        "--classroom",
        action="store_true",
        help="give every browser tab its own session (robot, target, gains, case, lesson, plots), kept across a "
        "reload; without it every browser shares one scene (e.g. on a projector)",
    )
    parser.add_argument(
        "--students",
        type=cli_args.students,
        default=DEFAULT_STUDENTS,
        metavar="N",
        help=f"with --classroom: seats at most, 1-{cli_args.MAX_STUDENTS} (default {DEFAULT_STUDENTS}); the seats "
        "share one process, so only about two can move at real time at once on a 2-core machine",
    )


def check_listen(host: str, port: int) -> None:
    """Raise :class:`DemoError` unless ``host:port`` can be listened on, before viser tries.

    viser retries a failed bind on the next 1,000 ports and then waits forever without a word, so a host
    that does not resolve, is not an address of this machine, or a busy port must be caught here: every
    address ``host`` resolves to is bound once, as the server will bind it.
    """
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (OSError, UnicodeError) as exc:  # gaierror, or the IDNA codec on an over-long label
        reason = getattr(exc, "strerror", None) or str(exc)
        hint = " (write an IPv6 address without brackets, e.g. ::1)" if host.startswith("[") else ""
        raise DemoError(
            f"invalid --host {host!r}: it does not resolve ({reason}){hint}; use 127.0.0.1 (this machine only) "
            "or 0.0.0.0 to share on every interface"
        ) from None
    for family, kind, proto, _, address in infos:
        with socket.socket(family, kind, proto) as sock:
            # Same options as the server's own listener, so a port in TIME_WAIT is not reported as busy.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if family == socket.AF_INET6:
                sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            try:
                sock.bind(address)
            except OSError as exc:
                if exc.errno == errno.EADDRINUSE:
                    raise DemoError(
                        f"port {port} on {host} is already in use (choose another one with --port)"
                    ) from None
                if exc.errno == errno.EADDRNOTAVAIL:
                    raise DemoError(
                        f"invalid --host {host!r}: {address[0]} is not an address of this machine; use 127.0.0.1 "
                        "(this machine only) or 0.0.0.0 to share on every interface"
                    ) from None
                raise DemoError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None


def parse_ghosts(text: str) -> tuple[str, ...]:
    from app.session.arms import GHOST_METHODS

    if text.strip() == "none":
        return ()
    names = tuple(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))
    for name in names or ("",):
        if name not in GHOST_METHODS:
            raise DemoError(f"invalid --ghosts {text!r}: expected 'none' or a comma list of {', '.join(GHOST_METHODS)}")
    return names


def urls(host: str, port: int) -> list[str]:
    """The URLs to print: the one to click, plus this machine's name when shared on a network."""
    if host in ("0.0.0.0", "::", ""):
        return [f"http://127.0.0.1:{port}", f"http://{socket.gethostname()}:{port}"]
    shown = f"[{host}]" if ":" in host else host
    return [f"http://{shown}:{port}"]


def start(
    args: argparse.Namespace, *, guarded: bool = True, clock: Callable[[], float] = time.monotonic
) -> tuple[Any, Any]:
    """Load the robot, check host and port, build the server and the demo; returns ``(server, demo)`` (started).

    ``guarded=False`` leaves the websocket unguarded (only ``benchmarks/load.py`` does, to measure the guard);
    ``clock`` is the guard's (its rate limits: tests inject a fake one).

    Raises:
        DemoError: bad robot or URDF, a host or port that cannot be listened on, bad options.
    """
    import robots
    from app.demo import Demo

    source = model_source(args)
    try:
        bundled = source[0] in robots.available()  # shared: a switch back to it finds the same model
        model = (robots.shared if bundled else robots.load)(source[0], ee_link=source[1])
    except FiError as exc:
        raise DemoError(str(exc)) from None
    except (OSError, ValueError) as exc:  # e.g. an unreadable or malformed file
        raise DemoError(f"cannot load {source[0]!r}: {exc}") from None
    ghosts = parse_ghosts(args.ghosts)
    runner = build_runner(args, model, source, ghosts)  # checks the scenario options before the server starts
    check_listen(args.host, args.port)
    server, guard = open_server(args.host, args.port, tuple(args.allowed_origins or ()), guarded=guarded, clock=clock)
    choices: dict[str, tuple[str, str | None]] = {name: (name, None) for name in robots.available()}
    if args.urdf is not None:
        choices = {f"{model.name} (your URDF)": source, **choices}
    if args.classroom:
        from app.classroom import Classroom
        from app.session.seats import Seats

        runner.stop()  # each seat builds its own, as this one was built
        classroom = Classroom(
            server, lambda: build_runner(args, model, source, ghosts), choices, Seats(args.students), guard=guard
        )
        classroom.robot_name = model.name
        classroom.start()
        return server, classroom
    server.gui.set_panel_label("fi-demo")
    demo = Demo(server, runner, choices, guard=guard)
    demo.start()
    return server, demo


def build_runner(args: argparse.Namespace, model: Any, source: tuple[str, str | None], ghosts: tuple[str, ...]) -> Any:
    """A runner on ``model`` set up as the command line asks: its scenario, scenario file or first screen.

    Raises:
        DemoError: an unknown scenario, both scenario options, or a scenario file the session refuses.
    """
    from app.session.commands import SetTargetSource
    from app.session.runner import Runner

    runner = Runner(model, ghosts=ghosts, model_source=source, sweep_cluster=sweep_cluster(args))
    if args.scenario is not None:
        if args.scenario not in runner.target_sources:
            raise DemoError(
                f"invalid --scenario {args.scenario!r}: expected one of " + ", ".join(map(repr, runner.target_sources))
            )
        runner.submit(SetTargetSource(args.scenario))
        runner.process_pending()
    if getattr(args, "scenario_file", None) is not None:
        if args.scenario is not None:
            raise DemoError("--scenario and --scenario-file exclude each other (a scenario file sets its own target)")
        load_scenario_file(runner, args.scenario_file)
    if args.scenario is None and getattr(args, "scenario_file", None) is None:
        from app.session.teach_commands import StartIntro

        runner.submit(StartIntro())  # the first screen plays the line through a singularity (issue 22, item 4)
        runner.process_pending()
    return runner


def sweep_cluster(args: argparse.Namespace):
    """The gain map's ``app.sweep.cluster.ClusterSpec`` from ``--workers``/``--scheduler``, or None.

    Raises:
        DemoError: one was given and Dask is not installed.
    """
    workers, scheduler = getattr(args, "workers", None), getattr(args, "scheduler", None)
    if workers is None and scheduler is None:
        return None
    from app.sweep import cluster  # imports no Dask itself

    try:
        cluster.require_dask()
    except cluster.ClusterError as exc:
        raise DemoError(f"{'--workers' if workers is not None else '--scheduler'}: {exc}") from None
    return cluster.ClusterSpec(workers=workers, scheduler=scheduler)


def load_scenario_file(runner: Any, path_text: str) -> None:
    """Set up the scenario file at ``path_text`` on the runner (before the server starts).

    Raises:
        DemoError: the file cannot be read, is not a scenario, or holds a value the session refuses.
    """
    import robots
    from app.session import scenario_file
    from app.session.teach_commands import LoadScenario

    try:
        content = Path(path_text).expanduser().read_bytes()
    except OSError as exc:
        raise DemoError(f"cannot read --scenario-file {path_text!r}: {exc.strerror or exc}") from None
    try:
        scenario_file.parse_scenario(content, tuple(robots.available()))
    except scenario_file.ScenarioFileError as exc:
        raise DemoError(f"--scenario-file {path_text!r}: {exc}") from None
    runner.submit(LoadScenario(content))
    frame = runner.settle()
    if frame.notice is not None and frame.notice.startswith(("rejected", "command failed", "could not load")):
        raise DemoError(f"--scenario-file {path_text!r}: {frame.notice}")


def model_source(args: argparse.Namespace) -> tuple[str, str | None]:
    """``(bundled name or absolute URDF path, ee_link)`` from ``--robot``/``--urdf``/``--ee``.

    Raises:
        DemoError: ``--ee`` without ``--urdf``, or an empty ``--urdf`` (an empty ``--robot`` is left to
            ``robots.load``, which lists the robots).
    """
    if args.ee is not None and args.urdf is None:
        raise DemoError("--ee needs --urdf (bundled robots have their end-effector set)")
    if args.urdf is None:
        return (DEFAULT_ROBOT if args.robot is None else args.robot), None
    if not args.urdf.strip():
        raise DemoError("--urdf '' is empty: expected the path of a .urdf file")
    # Absolute, so that the robot menu reloads the same file, and never mistaken for a bundled name.
    return str(Path(args.urdf).expanduser().absolute()), args.ee


def open_server(
    host: str,
    port: int,
    allowed_origins: tuple[str, ...],
    *,
    guarded: bool = True,
    clock: Callable[[], float] = time.monotonic,
) -> tuple[Any, Any]:
    """The ``viser.ViserServer`` on ``host:port`` (checked by :func:`check_listen` first) and its guard.

    The websocket guard (:mod:`app.guard`) is installed before any widget exists or any browser connects:
    it accepts connections only from the server's own origin and ``allowed_origins``, and lets through only
    well-formed, in-range values (docs/app.md, "Security model").

    Args:
        host: Address of this machine to listen on.
        port: 0..65535, 0 for any free port.
        allowed_origins: ``--allow-origin`` values, normalised ``scheme://host[:port]``: browser origins to
            accept besides the server's own.
        guarded: False leaves the websocket unguarded (for the load benchmark's comparison only).
        clock: The guard's monotonic clock, s (its rate limits).

    Returns:
        ``(server, guard)``; ``guard`` is None when not guarded.

    Raises:
        DemoError: the port was taken between the check and the bind.
    """
    import viser

    from app.guard import install_guard

    # viser prints its own URL banner as soon as it listens, before any widget exists: a script (or a
    # person) that opened that URL would meet a half-built demo. Ours is printed once the demo is ready.
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:  # lost a race for the port
        server.stop()
        raise DemoError(f"port {port} on {host} is already in use (choose another one with --port)")
    guard = install_guard(server, allowed_origins=allowed_origins, clock=clock) if guarded else None
    return server, guard


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo until Ctrl-C; returns the exit status."""
    logging.basicConfig(level=logging.WARNING, format="fi-demo: %(levelname)s: %(message)s")
    try:
        args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:  # --help (0) or a bad option (2), already printed as one line
        return int(exc.code or 0)
    try:
        server, demo = start(args)
    except DemoError as exc:
        print(f"fi-demo: error: {exc}", file=sys.stderr)
        return EXIT_USAGE

    def stop() -> None:
        demo.stop()
        with contextlib.redirect_stdout(io.StringIO()):  # viser's "(viser) Server stopped": ours follows
            server.stop()

    with StopSignals() as signals:
        mode = f" in classroom mode ({args.students} seats, one session per browser tab)" if args.classroom else ""
        for url in urls(args.host, server.get_port()):
            print(f"fi-demo: {demo.robot_name} running{mode}, open {url}", flush=True)
        if args.classroom:  # the teacher's page: the same address with the secret (keep it off the projector)
            from app.classroom import teacher_url

            for url in urls(args.host, server.get_port()):
                print(f"fi-demo: teacher's page (keep this link to yourself): {teacher_url(url, demo.teacher_token)}")
        print("fi-demo: press Ctrl-C to stop", flush=True)
        try:
            signals.wait()
        finally:
            signals.shut_down(stop)
    print("fi-demo: stopped", flush=True)
    return 0
