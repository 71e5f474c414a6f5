"""The demo's view layer: viser widgets and scene nodes that draw frames and send commands.

Why this layout: the view is thin on purpose. It reads nothing but the immutable
:class:`app.session.frame.Frame` the runner publishes, and writes nothing but commands, so it cannot
meet half-switched state and every behaviour worth testing lives in :mod:`app.session`.

* :mod:`~app.view.handlers`: value -> command, one named function per control (no viser);
* :mod:`~app.view.bindings`: widgets bound to handlers; values in force shown without echo;
* :mod:`~app.view.panel`: the control panel's folders and its refresh; :mod:`~app.view.status` its texts;
* :mod:`~app.view.plots`: the live charts (units, ticks that show magnitudes);
* :mod:`~app.view.scene`, :mod:`~app.view.robot_view`, :mod:`~app.view.camera`: the 3D scene, the
  robots' meshes (ghosts fading in as they part), the camera framing.
"""
