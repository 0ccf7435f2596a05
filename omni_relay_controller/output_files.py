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

"""The output files of the command-line tools: checked before a run, written whole or not at all.

:func:`check_output_path` and :func:`check_plot_format` refuse, before a long run, an output
that cannot be written (one line naming the option). :func:`written` writes an output
(:func:`written_text` for a text file) through a temporary file beside it, renamed onto
the path only once it is complete: a
write that fails (a full disk) leaves neither a half-written file that looks complete nor
a damaged previous one; a path that is not a regular file (``/dev/stdout``, a pipe) is
written in place.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import sys

from omni_msgs_config.params import ConfigError
from omni_relay_controller.optional import agg_figure

#: Suffix numbers of the temporary files of this process.
_TEMPORARY = itertools.count()


def check_output_path(flag: str, path) -> None:
    """Refuse an output file that cannot be written, before a long run makes it.

    Opens ``path`` for appending (which creates it) and removes it again if it did not
    exist, so a missing directory, a directory in its place or a read-only place is a
    one-line :class:`ConfigError` naming ``flag``.
    """
    existed = os.path.lexists(path)
    try:
        with open(path, 'a', encoding='utf-8'):
            pass
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise ConfigError(f'{flag}: cannot write {path}: {reason}') from None
    if not existed:
        try:
            os.unlink(path)
        except OSError:
            pass


def check_distinct(outputs, inputs=()) -> None:
    """Refuse two outputs of one run that name the same file (the second clobbered the first).

    ``outputs``: (flag, path) pairs, a path None when not asked for; ``-`` (stdout) is not
    a file. ``inputs``: (flag, path) pairs of the files the run reads (``--config``): an
    output that names one would overwrite it.
    """
    for flag, path in inputs:
        for out_flag, out_path in outputs:
            if path is not None and out_path is not None and str(out_path) != '-' and \
                    os.path.realpath(out_path) == os.path.realpath(path):
                raise ConfigError(f'{out_flag} names the {flag} file {path} the run reads: '
                                  'it would be overwritten; write the output elsewhere')
    seen = {}
    for flag, path in outputs:
        if path is None or str(path) == '-':
            continue
        key = os.path.realpath(path)
        if key in seen:
            raise ConfigError(f'{seen[key]} and {flag} name the same file {path}: the second '
                              'would overwrite the first; give each its own')
        seen[key] = flag


def check_plot_format(flag: str, path) -> None:
    """Refuse a figure file name whose extension matplotlib cannot write, or that has none.

    matplotlib writes a name without an extension as that name plus ``.png``: another file
    than the one :func:`check_output_path` checked (and would clobber an existing one).
    """
    suffix = os.path.splitext(str(path))[1].lower().lstrip('.')
    formats = agg_figure().canvas.get_supported_filetypes()
    if not suffix:
        raise ConfigError(f'{flag}: {path} has no extension to take the figure\'s format '
                          f'from; name one of {", ".join(sorted(formats))} (e.g. {path}.png)')
    if suffix not in formats:
        raise ConfigError(f'{flag}: cannot write a .{suffix} figure; use one of '
                          f'{", ".join(sorted(formats))}')


def stdout_failed(tool: str, error: OSError) -> str:
    """Return the one line for a standard output that cannot be written (``| head``, full).

    Standard output is then pointed at /dev/null, so that Python's own flush at exit does
    not print a second report ('Exception ignored ... BrokenPipeError') nor exit 120.
    """
    with contextlib.suppress(OSError, ValueError, AttributeError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return (f'{tool}: error: cannot write to standard output: '
            f'{error.strerror or type(error).__name__}')


class OutputError(RuntimeError):
    """An output that could not be written after the run (exit 1: the input was fine)."""


@contextlib.contextmanager
def written(flag: str, path):
    """Yield the path to write ``path``'s content to; on success it becomes ``path``.

    The yielded path is a new file beside the target (the target's directory and
    extension, so matplotlib infers the same format), renamed onto it (the target of a
    symbolic link) when the block ends without an exception, removed when it raises. A
    target that exists and is not a regular file is yielded itself. An OSError (a full
    disk) is :class:`OutputError`, one line naming ``flag`` and ``path``.
    """
    target = os.path.realpath(path)
    if os.path.exists(target) and not os.path.isfile(target):
        temporary = None
    else:
        head, tail = os.path.split(target)
        stem, suffix = os.path.splitext(tail)
        temporary = os.path.join(head, f'.{stem}.partial-{os.getpid()}-{next(_TEMPORARY)}'
                                 f'{suffix}')
    try:
        yield str(path) if temporary is None else temporary
        if temporary is not None:
            os.replace(temporary, target)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise OutputError(f'{flag}: cannot write {path}: {reason}') from None
    finally:
        if temporary is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temporary)


@contextlib.contextmanager
def written_text(flag: str, path):
    """Yield a text stream (UTF-8) whose content becomes ``path``, as :func:`written` does."""
    with written(flag, path) as temporary, open(temporary, 'w', encoding='utf-8') as stream:
        yield stream
