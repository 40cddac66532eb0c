"""Shared fixtures: one robot per test session."""

import pytest

from wbc.model.robot import load_robot


@pytest.fixture(scope="session")
def talos():
    """talos_reduced, loaded once."""
    return load_robot("talos_reduced")
