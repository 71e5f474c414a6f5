"""The demo's session layer: everything that runs the simulation, and nothing that draws it (no viser).

Why this layout: each concept the demo juggles is one small module, so that a change of one (how ghosts
are chosen, how a case plays, how time is paced) is one edit, and each is tested without a browser.

* :mod:`~app.session.commands`: what the view may ask (frozen values, SI units);
* :mod:`~app.session.dispatch`: what each command does to the session (one function per command);
* :mod:`~app.session.session`: the state machine and its invariants (robot, units, parameters);
* :mod:`~app.session.arms`: the main arm and the ghosts (one ``fi_core.Simulation`` each);
* :mod:`~app.session.target_source` and :mod:`~app.session.targets`: the reference (drag, trajectories);
* :mod:`~app.session.case_player`: the paper's case studies in the demo (units, texts, loop);
* :mod:`~app.session.obstacle`: the obstacle settings;
* :mod:`~app.session.recorder`, :mod:`~app.session.history`, :mod:`~app.session.diagnostics`: the
  recorded run (monotonic clock, ring buffers, per-step scalars in SI);
* :mod:`~app.session.units`: metres, or centimetres for Case III, and the conversions at the boundary;
* :mod:`~app.session.loader`: robots and cases loaded off the simulation thread, coalesced;
* :mod:`~app.session.pacing`: steps due against an injected clock, real-time factor;
* :mod:`~app.session.frame`: the immutable frame, everything the view draws;
* :mod:`~app.session.runner`: the one writer thread (queue, tickets, pacing loop, fault containment).

A test imports every module here in a fresh interpreter and checks that viser was not loaded.
"""
