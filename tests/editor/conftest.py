"""Shared editor fixtures: a saved basic database, and a fresh editor on it per test."""

from __future__ import annotations

import pytest

from topoik_robot.database import MotionDatabase
from topoik_robot.editor import PostureEditor


@pytest.fixture(scope="module")
def db_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("editor_db") / "basic.npz"
    MotionDatabase.default("basic").save(path)
    return path


@pytest.fixture(scope="module")
def db(db_file):
    return MotionDatabase.load(db_file)


@pytest.fixture
def editor(db):
    return PostureEditor(db)
