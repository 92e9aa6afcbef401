"""Shared test set-up.

Tests run from a scratch directory, so that ``python -m mlmp_brian`` in a
subprocess (whose ``sys.path`` starts with the working directory) imports the
installed package, never the checkout's ``mlmp_brian/`` by accident, and nothing
is written into the checkout.
"""
import os

import matplotlib
import pytest

matplotlib.use("Agg")


@pytest.fixture(autouse=True, scope="session")
def _scratch_cwd(tmp_path_factory):
    old = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(old)
