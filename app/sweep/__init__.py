"""Gain map: sweep scenarios over a grid of gains, headless, here or on Dask.

Viser-free: :mod:`app.sweep.scenario` (what is swept), :mod:`app.sweep.grid` (the gain axes),
:mod:`app.sweep.tiles` (the grid cut into tiles, each one batched run), :mod:`app.sweep.engine` (a study's
tiles and its results), :mod:`app.sweep.executor` (who runs the tiles: this process) and
:mod:`app.sweep.cluster` (or a Dask cluster, imported only when asked for), :mod:`app.sweep.store` (finished
tiles on disk, for ``--resume``), :mod:`app.sweep.job` (a sweep in a worker process, with progress and
cancel), :mod:`app.sweep.figures` (heat maps), :mod:`app.sweep.outputs` (the files written),
:mod:`app.sweep.progress` (the progress bar) and :mod:`app.sweep.cli` (``fi-demo sweep``).
"""
