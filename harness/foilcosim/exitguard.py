"""End a process that loaded pythonfmu FMUs without running native library finalizers.

pythonfmu 0.7.0's binary resets a static ``shared_ptr`` in its library destructor
(``finalizePythonInterpreter``) after the C++ runtime has already destroyed it: valgrind shows
an invalid read of freed memory in every process that loaded one of our FMUs, at exit, and about
one exit in twenty then aborts with glibc's "corrupted double-linked list" (exit status -6),
after all results were written. Our own processes (the ``foilcosim`` CLI, the study workers, the
test session) therefore end with :func:`hard_exit`: standard streams and logging flushed, then
``os._exit``. Hosts we do not control (``fmpy simulate``, libcosim) can still hit the bug at exit;
docs/decisions.md.
"""

from __future__ import annotations

import atexit
import logging
import os
import sys
from typing import NoReturn


def hard_exit(code: int = 0) -> NoReturn:
    """Flush stdout, stderr and logging, then leave with ``code`` without native finalizers."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    logging.shutdown()
    os._exit(int(code))


def exit_guard(code: int = 0) -> None:
    """Register :func:`hard_exit` to run first at interpreter exit (atexit runs LIFO)."""
    atexit.register(hard_exit, code)
