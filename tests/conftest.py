import os

import numpy as np
import pytest
import warp as wp

wp.config.quiet = True
wp.init()


@pytest.fixture
def device():
    """Tests run on Warp's CPU backend unless WARPTEX_TEST_DEVICE says otherwise."""
    return os.environ.get("WARPTEX_TEST_DEVICE", "cpu")


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
