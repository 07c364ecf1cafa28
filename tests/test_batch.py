"""Chunking, storing results as they come, and the progress bar."""

import pytest

from ctograph.constraints import ConfigError
from ctograph.experiments.batch import Progress, check_chunk_size, duration, pack, store_results


def test_pack_never_splits_a_group_and_keeps_the_order():
    groups = [[1, 2], [3], [4, 5, 6], [7], [8, 9]]
    assert pack(groups, 1, 3, 100) == [[1, 2, 3], [4, 5, 6], [7, 8, 9]]
    assert pack(groups, 1, 1, 100) == groups
    assert pack(groups, 1, 100, 100) == [list(range(1, 10))]
    assert pack([], 4, None, 100) == []


def test_pack_sizes_chunks_for_the_workers():
    items = [[i] for i in range(1000)]
    # about max(16, 8 x workers) chunks, at most max_chunk items each
    assert len(pack(items, 1, None, 1000)) == 16
    assert len(pack(items, 4, None, 1000)) == 32
    assert max(len(c) for c in pack(items, 1, None, 10)) == 10
    assert len(pack([[1], [2]], 8, None, 10)) == 2


def test_chunk_size_must_be_a_positive_integer():
    check_chunk_size(None)
    check_chunk_size(3)
    for bad in (0, -1, 2.5, True, "4"):
        with pytest.raises(ConfigError, match="chunk_size"):
            check_chunk_size(bad)


def test_store_results_stores_each_and_closes_the_results_on_error():
    stored, parts, closed = [], [], []

    def results():
        try:
            yield from ([1, 2], [3], [4, 5])
        finally:
            closed.append(True)

    store_results(results(), lambda r: stored.append(r) or len(r), Progress("x", "runs", 5, 0,
                  True), parts.append)  # fmt: skip
    assert stored == [[1, 2], [3], [4, 5]] and parts == [2, 1, 2] and closed == [True]

    def failing(r):
        raise OSError("disk full")

    closed.clear()
    gen = results()
    with pytest.raises(OSError, match="disk full"):
        store_results(gen, failing, Progress("x", "runs", 5, 0, True))
    assert closed == [True]  # the workers behind the results are stopped


def test_progress_shows_nothing_when_quiet_or_done(capsys):
    for quiet, done in ((True, 0), (False, 5)):
        with Progress("x", "runs", 5, done, quiet) as advance:
            advance(1)
    assert capsys.readouterr().err == ""
    with Progress("sweepname", "worlds", 4, 1, False) as advance:
        advance(3)
    err = capsys.readouterr().err
    assert "sweepname" in err and "4/4" in err and "worlds" in err


def test_duration():
    assert [duration(s) for s in (0.4, 59, 61, 3725, float("inf"))] == [
        "0 s", "59 s", "1:01", "1:02:05", "?",
    ]  # fmt: skip
