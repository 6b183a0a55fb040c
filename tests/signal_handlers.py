"""`kept`: the signal handlers a test found, put back whatever the test did (else a failing
test could leave pytest without its own SIGINT handler, or with one of the console's)."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterable, Iterator


@contextlib.contextmanager
def kept(numbers: Iterable[int]) -> Iterator[None]:
    before = {n: signal.getsignal(n) for n in numbers}
    try:
        yield
    finally:
        for number, handler in before.items():
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)
