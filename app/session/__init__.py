"""The demo's session layer: everything that runs the simulation, and nothing that draws it (no viser).

Why this layout: each concept the demo juggles is one small module, so that a change of one (how ghosts
are chosen, how a case plays, how time is paced) is one edit, and each is tested without a browser.

The loop:

* :mod:`~app.session.runner`: the one writer thread (queue, tickets, pacing loop, fault containment);
* :mod:`~app.session.pacing`: steps due against an injected clock, real-time factor;
* :mod:`~app.session.rest`: when nothing moves, so that the runner stops stepping until a command;
* :mod:`~app.session.commands`: what the view may ask (frozen values, SI units);
* :mod:`~app.session.command_table`: every command type -> its handler, and ``apply`` (a refusal becomes
  the notice);
* :mod:`~app.session.dispatch`: what each demo command does to the session (one function per command);
* :mod:`~app.session.session`: the state machine and its invariants (robot, units, parameters);
* :mod:`~app.session.frame`: the immutable frame, everything the view draws;
* :mod:`~app.session.loader`: robots and cases loaded off the simulation thread, coalesced;
* :mod:`~app.session.seats`: a classroom's seats (``fi-demo --classroom``): one session per browser tab,
  found again after a reload, freed after a grace period (injected clock); the teacher's outside the cap;
* :mod:`~app.session.class_table`: the teacher's class table, one row per student seat from its frame.

What the session holds:

* :mod:`~app.session.arms`: the main arm and the ghosts (one ``fi_core.Simulation`` each);
* :mod:`~app.session.target_source`: the reference (the dragged target, a trajectory of
  :mod:`app.trajectories`, or the case being played);
* :mod:`~app.session.case_player`: the paper's case studies in the demo (units, texts, loop);
* :mod:`~app.session.obstacle`: the obstacle settings;
* :mod:`~app.session.joint_limits`: the joint-limit mode (off, objective row, clamp);
* :mod:`~app.session.units`: metres, or centimetres for Case III, and the conversions at the boundary;
* :mod:`~app.session.recorder`, :mod:`~app.session.history`, :mod:`~app.session.diagnostics`: the
  recorded run (monotonic clock, ring buffers, per-step scalars in SI);
* :mod:`~app.session.export`: the recorded run as one CSV file.

Teaching and tuning:

* :mod:`~app.session.teaching`: their state in one place (filter view, gain map, plots, lesson);
* :mod:`~app.session.teach_commands` and :mod:`~app.session.teach_dispatch`: their commands and what each
  does;
* :mod:`~app.session.filter_watch`: the filter view's numbers, at most 10 times a second;
* :mod:`~app.session.sweep_runner`: the gain map of the live session (one :mod:`app.sweep` job at a time);
* :mod:`~app.session.lesson_player`: which lesson step is shown, and setting its scene up by commands.
* :mod:`~app.session.ellipsoid_watch`: the per-method ellipsoids of every displayed arm, at most 10 times a
  second;
* :mod:`~app.session.watch_gate`: what those two share: on or off, computed once a period at most, for a new step;
* :mod:`~app.session.atlas_watch`: the singularity atlas over two joints of the main arm, and moving there;
* :mod:`~app.session.recording_file` and :mod:`~app.session.scenario_file`: a recorded demonstration (a zip)
  and a setup (JSON), written and read back with one clear error per bad file.

A test imports every module here in a fresh interpreter and checks that viser was not loaded;
``tests/test_code_shape.py`` checks that this list names every module.
"""
