"""Write a set of output files all or nothing: each under a temporary name first, moved in place at the end.

A run that fails half-way (a full disk, a plot that raises, Ctrl-C) leaves the previous outputs as they
were, never a new CSV beside an old figure.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def staged_files(out: Path, names: Iterable[str]) -> Iterator[dict[str, Path]]:
    """``{name: temporary path}`` in the folder ``out`` to write each of ``names`` to.

    When the block ends without an error, every file is moved to ``out / name``; either way no temporary
    file is left behind.
    """
    staged = {name: out / f".{name}.partial" for name in names}
    try:
        yield staged
        for name, path in staged.items():
            path.replace(out / name)
    finally:
        for path in staged.values():
            path.unlink(missing_ok=True)
