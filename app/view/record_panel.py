"""The "Record and scenarios" folder: record a demonstration (the 3D scene, the plots' data, the setup) and
save or load the setup as a scenario file.

*Record* starts viser's scene serialiser (``server.get_scene_serializer()``, every scene message from now on,
after a snapshot of the scene as it is); the demo's render loop calls :meth:`SceneRecorder.after_render`
after each frame, which inserts the wall time elapsed since the previous one, so the recording plays back
at the speed it was seen. While recording, a board beside the robot shows the error and joint-speed charts
of the last seconds (:mod:`app.view.plot_board`): being part of the scene, the plots follow the replay's
timeline. *Stop* (or ``MAX_SECONDS``) ends it and sends the recording (:mod:`app.session.recording_file`)
to the browser that clicked; ``fi-demo replay FILE`` plays it anywhere fi-demo is installed.

*Save scenario* downloads the setup as JSON (:mod:`app.session.scenario_file`); *Load scenario* uploads one,
which the session sets up (a bad file is named on the status line; the demo goes on).
"""

from __future__ import annotations

import datetime
import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from app.session import recording_file, scenario_file
from app.session import teach_commands as tc
from app.session.frame import Frame
from app.view.exporter import file_name, frame_csv
from app.view.plot_board import CHARTS, PlotBoard
from app.view.plot_board import SECONDS as PLOT_SECONDS

MAX_SECONDS = 120.0
"""Longest recording, s of wall time (the plots' history holds 2 minutes)."""


class SceneRecorder:
    """Records the shared scene with viser's serialiser; thread-safe (buttons run on viser's pool, the
    render loop on its own thread).

    Args:
        server: The viser server.
        clock: Seconds, monotonic (tests inject one).
    """

    def __init__(self, server: viser.ViserServer, clock: Callable[[], float] = time.monotonic) -> None:
        self.server = server
        self.clock = clock
        self._lock = threading.Lock()
        self._serializer: Any = None
        self._start = self._last = 0.0
        self.start_frame: Frame | None = None

    @property
    def recording(self) -> bool:
        return self._serializer is not None

    def elapsed(self) -> float:
        """Seconds recorded so far (0 when not recording)."""
        with self._lock:
            return self.clock() - self._start if self._serializer is not None else 0.0

    def start(self, frame: Frame) -> bool:
        """Start recording (False if already recording)."""
        with self._lock:
            if self._serializer is not None:
                return False
            self._serializer = self.server.get_scene_serializer()
            self._start = self._last = self.clock()
            self.start_frame = frame
            return True

    def after_render(self) -> bool:
        """The time since the previous frame goes into the recording; True when ``MAX_SECONDS`` are reached."""
        with self._lock:
            if self._serializer is None:
                return False
            now = self.clock()
            self._serializer.insert_sleep(max(0.0, now - self._last))
            self._last = now
            return now - self._start >= MAX_SECONDS

    def stop(self, frame: Frame) -> bytes | None:
        """Stop; returns the recording file (None if not recording)."""
        with self._lock:
            serializer, self._serializer = self._serializer, None
            if serializer is None:
                return None
            duration = self._last - self._start
            start = self.start_frame
        scene = serializer.serialize()
        meta = {
            "robot": frame.robot.name,
            "duration_s": round(duration, 3),
            "viser_version": viser.__version__,
            "session_t_start_s": float(start.t) if start is not None else 0.0,
            "session_t_end_s": float(frame.t),
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        }
        scenario = scenario_file.dumps(start if start is not None else frame)
        return recording_file.write_recording(scene, frame_csv(frame), scenario, meta)


def recording_name(frame: Frame) -> str:
    """``fi-demo-<robot>.fidemo.zip``."""
    return file_name(frame).removesuffix(".csv") + ".fidemo.zip"


class RecordPanel:
    """The Record and scenarios folder.

    Args:
        server: The viser server.
        submit: Queues a command (``Runner.submit``).
        latest: Returns the latest frame.
        colors: Arm name -> RGB (the plot board's series).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        submit: Callable[[Any], int],
        latest: Callable[[], Frame],
        colors: dict[str, tuple[int, int, int]],
    ) -> None:
        self.server = server
        self.submit = submit
        self.latest = latest
        self.recorder = SceneRecorder(server)
        self.board = PlotBoard(server, colors)
        self.sent: list[str] = []
        """Names of the files sent (recordings and scenarios), oldest first."""
        gui = server.gui
        with gui.add_folder("Record and scenarios", expand_by_default=False):
            records = getattr(server, "records_scene", True)  # a classroom seat's scene is its browser's only
            self.gui_record = gui.add_button(
                "Record",
                icon=viser.Icon.PLAYER_RECORD,
                disabled=not records,
                hint="the 3D scene and the plots"
                if records
                else "recording needs the shared scene: fi-demo without --classroom",
            )
            self.gui_record.on_click(self.on_record)
            self.gui_stop = gui.add_button("Stop and download", icon=viser.Icon.PLAYER_STOP, visible=False)
            self.gui_stop.on_click(self.on_stop)
            self.gui_status = gui.add_markdown("_Replay a recording with `fi-demo replay FILE`._")
            self.gui_save = gui.add_button("Save scenario", icon=viser.Icon.DEVICE_FLOPPY, hint="the setup, as JSON")
            self.gui_save.on_click(self.on_save)
            self.gui_load = gui.add_upload_button(
                "Load scenario", icon=viser.Icon.UPLOAD, mime_type="application/json", hint="a saved scenario"
            )
            self.gui_load.on_upload(self.on_load)
        self._shown: tuple[bool, int] | None = None

    # ------------------------------------------------------------------ buttons (viser's thread pool)
    def on_record(self, _: Any) -> None:
        if not getattr(self.server, "records_scene", True):
            return  # the button is disabled there; a forged click records nothing
        frame = self.latest()
        self.board.show(frame)  # before the serialiser's snapshot: the board is in the recording from t = 0
        if not self.recorder.start(frame):
            return
        self.gui_record.visible, self.gui_stop.visible = False, True

    def on_stop(self, event: Any) -> None:
        self._finish(getattr(event, "client", None))

    def _finish(self, client: Any) -> None:
        frame = self.latest()
        data = self.recorder.stop(frame)
        self.board.hide()
        self.gui_record.visible, self.gui_stop.visible = True, False
        if data is None:
            return
        name = recording_name(frame)
        (client if client is not None else self.server).send_file_download(name, data, save_immediately=True)
        self.sent.append(name)
        self.gui_status.content = f"Sent **{name}** ({len(data) / 1e6:.2f} MB). Replay it: `fi-demo replay {name}`."

    def on_save(self, event: Any) -> None:
        frame = self.latest()
        name = file_name(frame).removesuffix(".csv") + "-scenario.json"
        client = getattr(event, "client", None)
        (client if client is not None else self.server).send_file_download(
            name, scenario_file.dumps(frame), save_immediately=True
        )
        self.sent.append(name)

    def on_load(self, event: Any) -> None:
        uploaded = event.target.value
        self.submit(tc.LoadScenario(bytes(uploaded.content)))

    # ------------------------------------------------------------------ render thread
    def after_render(self, frame: Frame) -> None:
        """After each scene frame: the plot board, the recording's clock, the automatic stop."""
        if self.recorder.recording:
            self.board.render(frame)
        if self.recorder.after_render():
            self._finish(None)

    def refresh(self, frame: Frame) -> None:
        """The status line while recording."""
        if self.recorder.recording:
            axes = "; ".join(caption for _, caption, _, _ in CHARTS)
            self.gui_status.content = (
                f"**Recording** {self.recorder.elapsed():.0f} s (at most {MAX_SECONDS:.0f} s). Plot board, log "
                f"scales, last {PLOT_SECONDS:.0f} s: {axes}."
            )
