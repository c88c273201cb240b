import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def og():
    import pkmsens

    return pkmsens.Orthoglide()


def random_poses(rng, n, lo=-73.21, hi=126.79):
    return rng.uniform(lo, hi, size=(n, 3))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
