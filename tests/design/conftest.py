"""Small studies shared by the design tests."""

import pytest
from _fixtures import SMALL_STUDY  # tests/_fixtures.py


@pytest.fixture
def small_study(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL_STUDY)
    return path


@pytest.fixture
def small_text():
    return SMALL_STUDY
