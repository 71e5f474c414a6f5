"""The demo's view layer: viser widgets and scene nodes that draw frames and send commands.

Why this layout: the view is thin on purpose. It reads nothing but the immutable
:class:`app.session.frame.Frame` the runner publishes, and writes nothing but commands, so it cannot
meet half-switched state and every behaviour worth testing lives in :mod:`app.session`.

Value -> command (no viser):

* :mod:`~app.view.handlers`: one named function per control; :mod:`~app.view.teach_handlers` the same
  for the teaching panels;
* :mod:`~app.view.applicability`: which controls do nothing for the current method, ghosts and task, and why.

Widgets:

* :mod:`~app.view.bindings`: widgets bound to handlers; values in force shown without echo;
* :mod:`~app.view.panel`: the control panel's folders and its refresh; :mod:`~app.view.status` its texts;
* :mod:`~app.view.solver_folder`: the Solver folder; :mod:`~app.view.log_control`: a log slider with a
  value box (Γ, w0, α_f);
* :mod:`~app.view.joint_limit_controls`: the Joint limits folder and its margin chart;
* :mod:`~app.view.exporter`: the Export button (one CSV download);
* :mod:`~app.view.teach_panel`: the teaching panels together: :mod:`~app.view.filter_panel` (the filter
  view), :mod:`~app.view.sweep_panel` (the gain map), :mod:`~app.view.lesson_panel` (the lessons),
  :mod:`~app.view.ellipsoid_panel` (the per-method ellipsoids), :mod:`~app.view.atlas_panel` (the
  singularity atlas and its board) and :mod:`~app.view.record_panel` (record, save and load a scenario), with
  :mod:`~app.view.plot_board` (the plots drawn into the scene while recording);
* :mod:`~app.view.plots`: the live charts (units, ticks that show magnitudes), drawn with
  :mod:`~app.view.uplot_chart`.

The 3D scene:

* :mod:`~app.view.scene`, :mod:`~app.view.robot_view`, :mod:`~app.view.camera`: the scene and its gizmos,
  the robots' meshes (ghosts fading in as they part), the camera framing.

One browser's own view (``fi-demo --classroom``, :mod:`app.classroom`):

* :mod:`~app.view.client_view`: the server-like surface (GUI, scene, camera) of one browser, on which the
  view above draws unchanged;
* :mod:`~app.view.teacher_panel`: the teacher's folder (the class table, "Send my setup to everyone", the
  spotlight's choice);
* :mod:`~app.view.student_panel`: a student's "You" folder (the name the teacher's table shows);
* :mod:`~app.view.spotlight`: one student's arm, in grey, on every page of the class (its own thread).

``tests/test_code_shape.py`` checks that this list names every module.
"""
