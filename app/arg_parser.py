"""The argument parser of every ``fi-demo`` command line: a bad argument is one line, exit status 2.

Below both the command line (:mod:`app.cli_args`, :mod:`app.server`) and the paper reproduction
(:mod:`app.paper.reproduce`), so that the paper layer never imports the demo's command line.
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

EXIT_USAGE = 2
"""Exit status of a bad command line."""


class OneLineArgumentParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (no usage dump), exit status 2."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)
