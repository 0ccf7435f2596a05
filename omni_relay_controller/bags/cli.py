# Copyright 2026 omni_relay_controller maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""What the three bag CLIs share: a one-line argument parser, the error report, provenance."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys

from omni_relay_controller.bags.errors import BagError, EXIT_USAGE, one_line, UsageError
from omni_relay_controller.bags.provenance import describe_machine, machine_info, recorded_machine


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        self.exit(EXIT_USAGE, f'{self.prog}: error: {one_line(message)} (see --help)\n')


def report(prog: str, error: BaseException) -> int:
    """Print ``error`` as one line on stderr; return its exit status."""
    print(f'{prog}: error: {one_line(error)}', file=sys.stderr)
    return error.exit_code if isinstance(error, BagError) else 1


def finite(name: str, value: float, *, minimum: float | None = None, exclusive: bool = False,
           maximum: float | None = None) -> float:
    """Check a float option: finite and in range, else :class:`UsageError` (one line)."""
    if value is None:
        return value
    low = '' if minimum is None else (f' and > {minimum:g}' if exclusive else
                                      f' and >= {minimum:g}')
    high = '' if maximum is None else f' and <= {maximum:g}'
    ok = math.isfinite(value)
    if ok and minimum is not None:
        ok = value > minimum if exclusive else value >= minimum
    if ok and maximum is not None:
        ok = value <= maximum
    if not ok:
        raise UsageError(f'{name} must be finite{low}{high}, got {value}')
    return value


def input_files(args) -> list:
    """Return the (flag, path) pairs of the files a bag tool reads: ``--config``, the bag's own.

    For ``output_files.check_distinct``: an output naming one would overwrite it (the bag's
    metadata.yaml, say). ``args.bag`` is a bag directory or one storage file.
    """
    bag = Path(args.bag)
    files = sorted(bag.iterdir()) if bag.is_dir() else [bag]
    return [('--config', args.config), *(('bag', f) for f in files)]


def print_provenance(prog: str, bag) -> None:
    """Print, on stderr, the run and machine a bag records and the machine reading it."""
    run = bag.run
    print(f'{prog}: recorded by omni_relay_controller {run.get("package_version", "?")} '
          f'(commit {run.get("git_commit", "unknown")}) on '
          f'{describe_machine(recorded_machine(run))}', file=sys.stderr)
    print(f'{prog}: running on {describe_machine(machine_info())}', file=sys.stderr)
