"""Gain map (issue 10 part 2): sweep the current scenario over a grid of two gains, headless.

Viser-free: :mod:`app.sweep.scenario` (what is swept), :mod:`app.sweep.grid` (the two gain axes),
:mod:`app.sweep.engine` (the batched runs and their result), :mod:`app.sweep.job` (the same in a worker
process, with progress and cancel), :mod:`app.sweep.figures` (heat maps) and :mod:`app.sweep.cli`
(``fi-demo sweep``).
"""
