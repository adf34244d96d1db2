"""Shared fixtures: the paper's Section 5.1 parameter set."""

import pytest

from rover.params import PAPER_INTERACTION, PAPER_SCREW, PAPER_SOIL


@pytest.fixture
def paper_set():
    return PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION
