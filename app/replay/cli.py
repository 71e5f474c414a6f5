"""``fi-demo replay FILE [--host H] [--port P]``: serve a recording offline and print the URL to open.

The file is checked first (:func:`app.session.recording_file.read_recording`): not a recording, truncated,
from a newer fi-demo, of a robot that is not bundled, unreadable: one line on stderr, exit 2, nothing served.
Ctrl-C stops the server.
"""

from __future__ import annotations

import sys
from pathlib import Path

from app import cli_args
from app.session.recording_file import RecordingFileError, read_recording
from app.stop_signals import StopSignals


def build_parser() -> cli_args.OneLineArgumentParser:
    parser = cli_args.OneLineArgumentParser(
        prog="fi-demo replay", description="Play a recorded demonstration back in the browser, offline."
    )
    parser.add_argument("file", help="a recording saved from the demo's Record folder (.fidemo.zip)")
    parser.add_argument("--host", type=cli_args.host, default="127.0.0.1", help="address to listen on (127.0.0.1)")
    parser.add_argument("--port", type=cli_args.port, default=8081, help="port, 0-65535 (default 8081; 0: any)")
    return parser


def load(path_text: str):
    """The checked recording at ``path_text``.

    Raises:
        RecordingFileError: unreadable, or not a usable recording (one line, naming the file).
    """
    import robots

    path = Path(path_text).expanduser()
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RecordingFileError(f"cannot read {path_text!r}: {exc.strerror or exc}") from None
    try:
        return read_recording(data, tuple(robots.available()))
    except RecordingFileError as exc:
        raise RecordingFileError(f"{path_text!r}: {exc}") from None


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``fi-demo replay``; returns the exit code."""
    from app.replay.player import Player

    try:
        args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        recording = load(args.file)
        player = Player(recording, args.host, args.port)
    except RecordingFileError as exc:
        print(f"fi-demo replay: error: {exc}", file=sys.stderr)
        return cli_args.EXIT_USAGE
    except OSError as exc:  # the port is taken, the host is not ours
        reason = exc.strerror or exc
        print(f"fi-demo replay: error: cannot listen on {args.host}:{args.port}: {reason}", file=sys.stderr)
        return cli_args.EXIT_USAGE
    with StopSignals() as signals:
        player.start()
        meta = recording.meta
        seconds = float(meta.get("duration_s", 0.0))
        print(f"fi-demo replay: {meta['robot']}, {seconds:.1f} s; open {player.url(args.host)}", flush=True)
        print("fi-demo replay: press Ctrl-C to stop", flush=True)
        try:
            signals.wait()
        finally:
            signals.shut_down(player.stop)
    print("fi-demo replay: stopped", flush=True)
    return 0
