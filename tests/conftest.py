"""Shared fixtures of the test suite."""

import pytest

from dynamics import KneeParameters


@pytest.fixture
def params() -> KneeParameters:
    """The thesis parameters (spec, Tables 2.1, 3.1, 4.1)."""
    return KneeParameters()
