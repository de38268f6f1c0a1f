"""Shared fixtures: a seeded random generator, headless matplotlib, figures rendered in the
test process."""

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
# report figures render in the test process (the commands' default is one worker process per
# CPU); the tests of the parallel path ask for workers explicitly
os.environ.setdefault("MODALID_FIGURE_WORKERS", "0")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never touch the global numpy state."""
    return np.random.default_rng(20261213)
