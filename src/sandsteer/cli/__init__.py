"""Command line: ``sandsteer force | wheel | sinkage | simulate | optimize | select | compare | evaluate |
calibrate | report``.

One module per command group, each with ``add_parsers(sub)`` that declares its commands and
returns their entries of the command table: :mod:`.wheel` (force, wheel, sinkage),
:mod:`.simulate`, :mod:`.sweep` (optimize, select, compare), :mod:`.experiments` (evaluate,
calibrate) and :mod:`.report`; the flag groups several commands share and the flags' number
types are declared once in :mod:`.flags`. :func:`main` builds the parser and the table once,
runs the command and turns its errors into exit statuses.

Each command parses its flags, calls one library function and prints; the records check the
values in their constructors. Bad input of any kind ends in exactly one line on stderr and exit
status 2; a disk that refuses a write (full, over quota, read-only) in one line and exit
status 1. The heavy libraries (Numba, SciPy, pandas, Matplotlib, trimesh, Dask) are imported
inside the commands that need them, after the checks that the flags alone decide.
"""

import argparse
import errno
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

from ..errors import InputError, SweepError
from . import experiments, report, simulate, sweep, wheel
from .flags import Exit, Parser, UsageError

EXIT_USAGE = 2
EXIT_CANNOT_WRITE = 1
#: A selection (optimize, select, compare) that found no feasible run.
EXIT_NO_FEASIBLE = sweep.EXIT_NO_FEASIBLE

#: The command groups, in the order ``sandsteer --help`` lists them.
GROUPS = (wheel, simulate, sweep, experiments, report)


class _VersionAction(argparse.Action):
    """--version: the installed version (looked up only when asked: importlib.metadata is slow)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"sandsteer {_version()}")
        parser.exit()


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("sandsteer")
    except PackageNotFoundError:  # run from a source tree that is not installed
        from .. import __version__

        return __version__


def build():
    """(parser, command table): the ``sandsteer`` parser with every command group's
    subcommands, and the table from command name to the function that runs it (parsed flags
    in, exit status out)."""
    parser = Parser(prog="sandsteer", allow_abbrev=False,
                    description="Wheel-sand forces on rover wheel meshes (DRFM, 3D-RFT).")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)
    table = {}
    for group in GROUPS:
        table.update(group.add_parsers(sub))
    return parser, table


def main(argv=None):
    """Entry point of the ``sandsteer`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # SIGTERM ends a command as Ctrl-C does: stored results stay, workers are stopped
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        code = _main(argv)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        # whoever read stdout has gone (sandsteer ... | head): stop quietly, as shell tools do;
        # stdout goes to /dev/null so that the interpreter's last flush cannot fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except OSError as exc:
        if exc.errno not in _CANNOT_WRITE:
            raise
        print(f"sandsteer: error: {_cannot_write(exc)}", file=sys.stderr)
        try:
            sys.stdout.flush()
        except OSError:  # stdout itself is on the full disk: its last flush must not fail again
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_CANNOT_WRITE
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


#: Errors of a file system that refuses a write, each ending a command in one line: what every
#: command writes is written complete or not at all (files.atomic_write), so nothing is lost.
_CANNOT_WRITE = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
                 errno.EROFS: "read-only file system", errno.EACCES: "permission denied",
                 errno.EPERM: "permission denied"}


def _cannot_write(exc):
    """The one line for an OSError of :data:`_CANNOT_WRITE`: the file, and for a full disk or
    quota how much space is left where it was to go."""
    reason = _CANNOT_WRITE[exc.errno]
    if exc.filename is None:
        return f"{reason} (writing the output)"
    if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return f"{exc.filename}: {reason}"
    import shutil

    folder = Path(os.path.abspath(exc.filename)).parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        free = shutil.disk_usage(folder).free
        size, unit = next((s, u) for s, u in ((1e9, "GB"), (1e6, "MB"), (1e3, "kB"), (1, "bytes")) if free >= s or s == 1)
        free = f"{free / size:.3g} {unit} free there"
    except OSError:
        free = "free space unknown"
    return f"{reason} to write {exc.filename} ({free}); make room and run the command again"


def _main(argv):
    started = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # one line or nothing: library warnings stay off the terminal
            parser, table = build()
            args = parser.parse_args(argv)
            args.started_s = started  # for commands that report their whole time
            return table[args.command](args)
    except Exit as exc:
        return exc.status
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except InputError as exc:
        print(f"sandsteer: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sandsteer: interrupted", file=sys.stderr)
        return 130
    except SweepError as exc:
        print(f"sandsteer: error: {exc}", file=sys.stderr)
        return 1
