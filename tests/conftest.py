"""Shared fixtures of the test suite."""

import signal
import threading
from collections.abc import Iterator

import pytest

from dynamics import KneeParameters


@pytest.fixture
def params() -> KneeParameters:
    """The thesis parameters (spec, Tables 2.1, 3.1, 4.1)."""
    return KneeParameters()


@pytest.fixture(autouse=True)
def _fail_instead_of_hanging() -> Iterator[None]:
    """An integrator can stall without end (LSODA, see docs/decisions.md#lsoda-stalls): fail after 120 s."""
    if not hasattr(signal, "SIGALRM") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum: int, frame: object) -> None:
        raise TimeoutError("test exceeded 120 s: an integrator stalled?")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(120)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
