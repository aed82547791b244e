"""Run the command line in this process, as a finished process would report it.

In-process runs cost milliseconds instead of an interpreter start; an exception that escapes
the command line fails the calling test with its traceback, as a crash of the real process
would. Tests that need a real process (``python -m``, the environment, the working folder)
use ``subprocess`` themselves.
"""

import contextlib
import io
import subprocess

from bbmujoco.cli import main


def run_in_process(*args: object) -> subprocess.CompletedProcess:
    """``bbmujoco *args`` in this process: its exit status, stdout and stderr."""
    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's --help and --version exit, as the process does
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())
