"""Recording files: a demonstration recorded in the browser, replayable anywhere fi-demo is installed.

A recording is a zip archive (``.fidemo.zip``) of four members:

* ``meta.json``: ``{"format": "fi-demo recording", "version": 1, "robot", "duration_s", "viser_version",
  "session_t_start_s", "session_t_end_s", "created_utc"}``;
* ``scene.viser``: the 3D scene over the run, recorded by viser's own scene serialiser (its client plays it
  back from ``?playbackPath=``, with a timeline, play/pause and speed);
* ``plots.csv``: the plots' data over the run (the Export CSV: every arm, SI units in the column names);
* ``scenario.json``: the setup at the start (:mod:`app.session.scenario_file`), to set the same scene up live.

:func:`read_recording` checks everything a replay needs and raises :class:`RecordingFileError` with one line
naming the problem: not a zip archive, truncated or corrupt, a member missing, not a recording, a newer
version, a robot that is not bundled, a scene that is not a viser recording.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from typing import Any

import fi_core as fc

FORMAT = "fi-demo recording"
VERSION = 1
"""The version this fi-demo writes and the newest it reads."""
MEMBERS = ("meta.json", "scene.viser", "plots.csv", "scenario.json")
MAX_BYTES = 512 * 2**20
"""Largest recording read (a 2-minute recording of the UR5 is a few MB)."""


class RecordingFileError(fc.FiError, ValueError):
    """A file that is not a usable recording; the message is one line naming what is wrong."""


@dataclass(frozen=True)
class Recording:
    """A recording's members, checked."""

    meta: dict[str, Any]
    scene: bytes
    """The ``.viser`` file."""
    plots_csv: bytes
    scenario: bytes


def write_recording(scene: bytes, plots_csv: bytes, scenario: bytes, meta: dict[str, Any]) -> bytes:
    """The zip archive of a recording (``meta`` gets the format and version)."""
    out = io.BytesIO()
    record = {"format": FORMAT, "version": VERSION, **meta}
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("meta.json", json.dumps(record, indent=2, allow_nan=False) + "\n")
        archive.writestr("scene.viser", scene, compress_type=zipfile.ZIP_STORED)  # already zstd-compressed
        archive.writestr("plots.csv", plots_csv)
        archive.writestr("scenario.json", scenario)
    return out.getvalue()


def read_recording(data: bytes, bundled: tuple[str, ...]) -> Recording:
    """Check and read a recording.

    Args:
        data: The file's bytes.
        bundled: The robots this fi-demo bundles (``robots.available()``).

    Raises:
        RecordingFileError: one line naming what is wrong.
    """
    if len(data) > MAX_BYTES:
        raise RecordingFileError(f"{len(data)} bytes, more than the {MAX_BYTES // 2**20} MiB a recording may have")
    if not zipfile.is_zipfile(io.BytesIO(data)):
        head = "a truncated recording" if data[:2] == b"PK" else "not an fi-demo recording"
        raise RecordingFileError(f"{head}: not a readable zip archive (an fi-demo recording is a .fidemo.zip)")
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            names = set(archive.namelist())
            missing = [m for m in MEMBERS if m not in names]
            if missing:
                raise RecordingFileError(f"not an fi-demo recording: {', '.join(missing)} missing from the archive")
            members = {name: archive.read(name) for name in MEMBERS}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        if isinstance(exc, RecordingFileError):
            raise
        raise RecordingFileError(f"a truncated or corrupt recording ({exc})") from None
    try:
        meta = json.loads(members["meta.json"])
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise RecordingFileError("not an fi-demo recording: meta.json is not JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise RecordingFileError(f'not an fi-demo recording (meta.json has no "format": "{FORMAT}")')
    version = meta.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise RecordingFileError(f"meta.json: version {version!r} is not a positive integer")
    if version > VERSION:
        raise RecordingFileError(
            f"made by a newer fi-demo (recording version {version}; this one reads up to {VERSION})"
        )
    robot = meta.get("robot")
    if robot not in bundled:
        raise RecordingFileError(f"robot {robot!r} is not bundled with this fi-demo (bundled: {', '.join(bundled)})")
    duration = meta.get("duration_s")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 <= duration < 1e6:
        raise RecordingFileError(f"meta.json: duration_s {duration!r} is not a number of seconds")
    scene = members["scene.viser"]
    # viser's format: the uncompressed size (8 bytes, little-endian), then a zstd frame (magic 28 b5 2f fd).
    if len(scene) < 12 or scene[8:12] != b"\x28\xb5\x2f\xfd":
        raise RecordingFileError("scene.viser is not a viser scene recording")
    return Recording(meta, scene, members["plots.csv"], members["scenario.json"])
