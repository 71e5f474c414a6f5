"""The ``fi-demo`` command line.

``fi-demo [--robot NAME | --urdf PATH [--ee LINK]] [--host H] [--port P] [--allow-origin O]`` starts the demo,
``fi-demo robots`` lists the bundled robots, ``fi-demo reproduce CASE`` regenerates the paper's figures,
``fi-demo sweep [...]`` sweeps a scenario over a grid of gains (``app.sweep.cli``, its own ``--help``),
``fi-demo atlas`` maps the singularities over two joints, ``fi-demo replay FILE`` plays a recording back.
"""

from __future__ import annotations

import os
import sys

# Before NumPy loads: every product here is tiny (6 x 6, or stacks of them in a sweep), and extra BLAS threads
# only spin on a small machine (a 144-robot gain-map batch steps ~30 % faster with one). The sweep's worker
# processes inherit the setting. A value the user set is kept.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "reproduce":
        from app.paper import reproduce

        return reproduce.main(argv[1:])
    if argv and argv[0] == "sweep":
        from app.sweep import cli as sweep_cli

        return sweep_cli.main(argv[1:])
    if argv and argv[0] == "atlas":
        from app.atlas import cli as atlas_cli

        return atlas_cli.main(argv[1:])
    if argv and argv[0] == "replay":
        from app.replay import cli as replay_cli

        return replay_cli.main(argv[1:])
    if argv and argv[0] == "robots":
        import robots

        for name in robots.available():
            print(name)
        return 0
    from app import server

    return server.main(argv)


if __name__ == "__main__":
    raise SystemExit(main())
