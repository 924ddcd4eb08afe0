"""Fixtures shared by the test modules, and the test layers.

`make test-fast` runs ``pytest -m "not slow and not browser"``: the core, about a minute.
`make test` runs everything. Besides the tests marked ``slow`` one by one, these whole
modules are slow: they start servers, Dask clusters or subprocess pipelines, fly many
missions, or derive the planner symbolically.
"""

from __future__ import annotations

import signal
from collections.abc import Callable

import pytest

from workbench._net import free_port as _free_port

# A shell's background job starts with SIGINT ignored, and an ignored signal stays ignored
# across exec: the Ctrl-C tests' subprocesses would never see the interrupt a user's
# terminal delivers.  A handled signal resets to the default in every child instead.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

SLOW_MODULES = frozenset({"test_app.py", "test_export.py", "test_reproduce.py", "test_sweep.py", "test_symbolic.py"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def free_port() -> Callable[[], int]:
    """A function returning a TCP port free on 127.0.0.1 at the time of the call."""
    return _free_port
