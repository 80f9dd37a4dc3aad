"""Shared fixtures (keep this file small)."""

import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def tests_importable():
    """Put the repository root on ``sys.path`` so worker processes can import test modules.

    Trial functions defined in a test module are pickled by reference
    (``tests.experiments.test_sweep.fn``); spawned workers and Ray workers copy the
    driver's ``sys.path``, so they can import them once the root is on it.
    """
    with pytest.MonkeyPatch.context() as mp:
        if str(REPO_ROOT) not in sys.path:
            mp.syspath_prepend(str(REPO_ROOT))
        yield REPO_ROOT
