"""Tiny hand-made worlds whose answers can be worked out by hand."""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from ctograph.graph import from_edges  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def _road_cache(tmp_path_factory):
    """Built road maps are cached in a folder of the test session, never the user's."""
    os.environ["CTOGRAPH_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture
def path3():
    """0 --(3)-- 1 --(4)-- 2 on the x axis: vertex 1 has degree 2, 0 and 2 degree 1."""
    return from_edges([[0.0, 0.0], [3.0, 0.0], [7.0, 0.0]], [[0, 1], [1, 2]])


@pytest.fixture
def star():
    """Centre 0 at (10, 10) with leaves 1 (right, 2), 2 (up, 3), 3 (left, 4)."""
    xy = [[10.0, 10.0], [12.0, 10.0], [10.0, 13.0], [6.0, 10.0]]
    return from_edges(xy, [[0, 1], [0, 2], [0, 3]])


@pytest.fixture
def triangle():
    """Right triangle 0 (0,0), 1 (3,0), 2 (0,4): sides 3, 4, 5."""
    return from_edges([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]], [[0, 1], [1, 2], [0, 2]])
