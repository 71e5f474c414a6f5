"""Every command the session accepts, and :func:`apply`: the one way the runner changes the session.

The table joins :data:`app.session.dispatch.HANDLERS` (the demo's commands) and
:data:`app.session.teach_dispatch.HANDLERS` (teaching and tuning). It lives here, above both, so that
neither has to import the other to complete it.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import fi_core as fc
from app.session import commands as cmd
from app.session import dispatch, teach_dispatch
from app.session import teach_commands as tc
from app.session.session import Session

logger = logging.getLogger(__name__)

HANDLERS: dict[type, Callable[[Session, Any], None]] = {**dispatch.HANDLERS, **teach_dispatch.HANDLERS}
"""Command type -> what it does."""

REJECTED = "rejected: "
"""How the notice of a refused command begins."""

NOT_THE_USER = (tc.StartIntro, cmd.SetIdle, dispatch.Loaded)
"""Commands the server itself sends (start-up, a browser connecting or leaving, a load finished): they do not
end the first screen's caption, every other command does."""


def apply(session: Session, command: Any) -> None:
    """Apply one command; a rejected one only sets the notice (nothing else changes). The user's next command
    clears the notice of a rejection (it was about an earlier input; a new rejection sets its own)."""
    session.recorder.force()  # the next step shows the effect at once (status line, plots)
    session.rest(False)  # whatever it changes, the simulation runs again (the runner rests it when still)
    if not isinstance(command, NOT_THE_USER):
        session.teaching.end_intro()
        if session.notice is not None and session.notice.startswith(REJECTED):
            session.notice = None
    handler = HANDLERS.get(type(command))
    if handler is None:
        session.notice = f"unknown command {command!r}"
        logger.warning(session.notice)
        return
    try:
        handler(session, command)
    except fc.FiError as exc:  # a bad value from a browser: say why, keep running
        session.notice = f"{REJECTED}{exc}"
        logger.info("command %r rejected: %s", command, exc)
    except Exception as exc:
        session.notice = f"command failed: {type(exc).__name__}: {exc}"
        logger.exception("command %r failed", command)
