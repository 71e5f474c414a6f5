"""Which controls do nothing for the frame's method, ghosts and task, and why (no viser).

The panel greys those out and puts the reason in their tooltip:

* Γ, "Modified law" and "Reset Θ" act on the FI only: greyed while neither the main arm nor a ghost shown
  runs the FI (e.g. pinv main with the FI ghost off);
* DLS δ acts on DLS only: greyed while neither the main arm nor a ghost shown runs DLS. DLS w0 stays live
  whatever the method: it is also the threshold of the near-singular warning and of the w plot's line;
* Λo acts on the orientation rows only: greyed in a position-only task (whose ‖e_o‖ plot is hidden).
"""

from __future__ import annotations

from app.session.frame import Frame

FI_CONTROLS = ("gamma", "modified", "reset_theta")
DLS_CONTROLS = ("dls_delta",)
POSE_CONTROLS = ("lambda_o",)
CONTROLS = (*FI_CONTROLS, *DLS_CONTROLS, *POSE_CONTROLS)
"""Every control this module may grey out (the panel's ``gui_<name>``)."""


def inapplicable(frame: Frame) -> dict[str, str]:
    """Control name -> why it does nothing now; the controls not listed apply."""
    running = {frame.params.method, *frame.ghosts}
    main = frame.arms["main"].label
    out: dict[str, str] = {}
    if "fi" not in running:
        why = f"FI only: the main arm runs {main} and no FI ghost is shown (tick 'Ghost: FI' or pick an FI method)"
        out.update(dict.fromkeys(FI_CONTROLS, why))
    if "dls" not in running:
        why = f"DLS only: the main arm runs {main} and no DLS ghost is shown (tick 'Ghost: DLS' or pick DLS)"
        out.update(dict.fromkeys(DLS_CONTROLS, why))
    if frame.position_only:
        out["lambda_o"] = "position-only task: there is no orientation to track (Task: full pose to use it)"
    return out
