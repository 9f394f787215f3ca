"""The ``vecontact`` command run in the test's own process.

What a user sees of a command is its exit status and its two streams:
``run_cli`` returns them as ``subprocess.run`` does, from ``vecontact.cli.main``
called here. Each subprocess would pay the interpreter start and the imports
again (about a second); ``python -m vecontact`` itself keeps a few tests of
its own (the README's main command, the output-file checks).
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess

from vecontact.cli import main


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """``vecontact *args`` (``cwd``: its working directory): returncode, stdout, stderr.

    An exit through ``SystemExit`` (argparse's usage errors, ``--help``) is its
    status, as for the process; any other exception propagates (in a process it
    would be a traceback, which the command must never show).
    """
    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
                if isinstance(exc.code, str):
                    print(exc.code, file=err)
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["vecontact", *argv], code, out.getvalue(), err.getvalue())
