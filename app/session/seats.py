"""The seats of a classroom (``fi-demo --classroom``): one private session per browser tab, kept across a reload.

A browser keeps its seat's token in its own storage; a browser that connects with the token of a seat whose
browser has left (a reload, Wi-Fi that dropped) within ``GRACE_SECONDS`` gets that seat back, with its
session as it was. A token that is unknown, malformed, or held by a browser still connected (a second tab of
the same browser shares its storage) gets a new seat. A seat whose browser has been gone longer is freed.
No viser here: the clock is injected, and a seat's runner is the caller's to make and stop.
"""

from __future__ import annotations

import re
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fi_core import FiError, InvalidParameterError

if TYPE_CHECKING:  # the type only: a seat holds a runner, seats.py needs none of its machinery
    from app.session.runner import Runner

GRACE_SECONDS = 60.0
"""How long a seat waits for its browser to come back before it is freed, s."""
TOKEN_PATTERN = re.compile(r"[0-9a-f]{32}")
"""A seat's token: 128 random bits as 32 lowercase hex digits (``secrets.token_hex(16)``)."""
NAME_LENGTH = 32
"""Characters a student's name may have."""
NAME_CHARACTERS = "letters, digits, spaces and . - ' (a letter or digit first)"
"""What a name may contain, as the refusal says it (nothing the teacher's markdown table would interpret)."""
_NAME = re.compile(r"[^\W_]+(?:[ .'-]+[^\W_]*)*")


class ClassFullError(FiError, RuntimeError):
    """Every seat is taken: the message says how many there are and what to do."""


@dataclass(eq=False)
class Seat:
    """One student's place: its token, its number (for "student N"), and what the caller keeps there."""

    token: str
    number: int
    client_id: int | None
    """The browser connected to it now, None while it is away."""
    left_at: float | None = None
    """When its browser left (the seats' clock), None while connected."""
    teacher: bool = False
    """The teacher's seat: outside the capacity (the teacher always gets in) and out of the class table."""
    runner: Runner | None = None
    """The seat's session, the caller's to make and stop (``app.classroom``); None until its first browser."""
    name: str = ""
    """The name its student typed ("" until then: :attr:`label` is then "student N")."""

    @property
    def label(self) -> str:
        """How the class table and the spotlight call this student: their name, else "student N"."""
        return self.name or ("teacher" if self.teacher else f"student {self.number}")


def student_name(text: Any) -> str:
    """A name as a student typed it, trimmed; "" (no name: "student N") for blank text.

    Raises:
        InvalidParameterError: not a string, longer than ``NAME_LENGTH``, or with a character other than
            ``NAME_CHARACTERS`` (names the text and what is allowed).
    """
    if not isinstance(text, str):
        raise InvalidParameterError("name", text, f"a text of at most {NAME_LENGTH} {NAME_CHARACTERS}")
    name = " ".join(text.split())
    if len(name) > NAME_LENGTH or (name and not _NAME.fullmatch(name)):
        raise InvalidParameterError("name", text, f"at most {NAME_LENGTH} {NAME_CHARACTERS}")
    return name


class Seats:
    """The seats of one classroom, safe to use from several threads.

    Args:
        capacity: Seats at most (>= 1).
        grace: Seconds a seat waits for its browser (``GRACE_SECONDS``).
        clock: Monotonic clock, s (tests inject a fake one).
        new_token: Returns a fresh token (default ``secrets.token_hex(16)``).
    """

    def __init__(
        self,
        capacity: int,
        grace: float = GRACE_SECONDS,
        clock: Callable[[], float] = time.monotonic,
        new_token: Callable[[], str] = lambda: secrets.token_hex(16),
    ) -> None:
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise InvalidParameterError("capacity", capacity, "an integer >= 1")
        self.capacity = capacity
        self.grace = float(grace)
        self._clock = clock
        self._new_token = new_token
        self._lock = threading.Lock()
        self._seats: dict[str, Seat] = {}
        self._numbers = 0

    def __len__(self) -> int:
        with self._lock:
            return len(self._seats)

    def seats(self) -> list[Seat]:
        """Every seat, in the order they were taken."""
        with self._lock:
            return sorted(self._seats.values(), key=lambda s: s.number)

    def claim(
        self,
        token: str | None,
        client_id: int,
        alive: Callable[[int], bool] = lambda _: True,
        teacher: bool = False,
    ) -> tuple[Seat, str]:
        """The seat of the browser ``client_id`` that brought ``token``; returns ``(seat, how)``.

        ``how`` is "returning" (the seat of ``token``, whose browser had left), "second tab" (a new seat: the
        seat of ``token`` is held by a browser still connected) or "new". ``alive(client_id)`` says whether a
        browser is still connected: a reload may connect before the old connection's end is reported. A
        teacher's seat (``teacher``) is never refused for capacity, and a student's token never finds it (nor
        the reverse).

        Raises:
            ClassFullError: a new student seat is needed and all ``capacity`` are taken.
        """
        with self._lock:
            seat = self._seats.get(token) if isinstance(token, str) and TOKEN_PATTERN.fullmatch(token) else None
            if seat is not None and seat.teacher != teacher:
                seat = None
            if seat is not None and not self._expired(seat):
                if seat.client_id is None or not alive(seat.client_id):
                    seat.client_id, seat.left_at = client_id, None
                    return seat, "returning"
                how = "second tab"
            else:
                how = "new"
            if not teacher and sum(not s.teacher for s in self._seats.values()) >= self.capacity:
                raise ClassFullError(
                    f"the class is full: all {self.capacity} seats are taken (a seat is freed "
                    f"{self.grace:.0f} s after its browser leaves; the teacher can restart fi-demo with a larger "
                    "--students)"
                )
            fresh = self._new_token()
            while fresh in self._seats:
                fresh = self._new_token()
            if not teacher:
                self._numbers += 1
            seat = Seat(token=fresh, number=0 if teacher else self._numbers, client_id=client_id, teacher=teacher)
            self._seats[fresh] = seat
            return seat, how

    def rename(self, seat: Seat, text: Any) -> str:
        """Give ``seat`` the name ``text`` (:func:`student_name`); returns the name now in force.

        Raises:
            InvalidParameterError: the text is not a name (the seat keeps its name).
        """
        name = student_name(text)
        with self._lock:
            seat.name = name
        return name

    def holder(self, token: str | None) -> int | None:
        """The browser connected to the seat of ``token`` now, or None (no such seat, or nobody on it)."""
        with self._lock:
            seat = self._seats.get(token) if isinstance(token, str) else None
            return None if seat is None else seat.client_id

    def leave(self, client_id: int) -> Seat | None:
        """The browser ``client_id`` left: its seat (None if it had none) waits ``grace`` seconds for it."""
        with self._lock:
            for seat in self._seats.values():
                if seat.client_id == client_id:
                    seat.client_id, seat.left_at = None, self._clock()
                    return seat
        return None

    def expire(self) -> list[Seat]:
        """Free the seats whose browser has been away longer than ``grace``; returns them (to release)."""
        with self._lock:
            gone = [seat for seat in self._seats.values() if self._expired(seat)]
            for seat in gone:
                del self._seats[seat.token]
            return gone

    def release(self, seat: Seat) -> None:
        """Free ``seat`` now (its session could not be set up)."""
        with self._lock:
            self._seats.pop(seat.token, None)

    def _expired(self, seat: Seat) -> bool:
        return seat.left_at is not None and self._clock() - seat.left_at > self.grace
