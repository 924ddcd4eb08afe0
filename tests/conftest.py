"""Fixtures shared by the test modules."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from workbench._net import free_port as _free_port


@pytest.fixture(scope="session")
def free_port() -> Callable[[], int]:
    """A function returning a TCP port free on 127.0.0.1 at the time of the call."""
    return _free_port
