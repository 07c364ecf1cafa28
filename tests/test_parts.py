"""The part store (atomic Parquet parts, keys, cleanup) and the store lock."""

import os

import pyarrow.parquet as pq
import pytest

from ctograph.constraints import ConfigError
from ctograph.experiments.lock import LOCK, StoreLock
from ctograph.experiments.parts import SET_ASIDE, PartStore, StoreWarning

COLUMNS = {"name": "string", "seed": "int64", "x": "float64", "ok": "bool"}


def rows(names, seeds):
    return {"name": list(names), "seed": list(seeds), "x": [0.5] * len(names),
            "ok": [True] * len(names)}  # fmt: skip


def test_parts_hold_their_keys_and_read_back(tmp_path):
    store = PartStore(tmp_path / "f", COLUMNS, ("name", "seed"))
    assert store.scan().unreadable == [] and store.stored == set()
    assert not (tmp_path / "f").exists()
    assert store.read().num_rows == 0 and store.read().schema == store.schema()
    first = store.write(rows("ab", [0, 0]))
    store.write(rows("a", [1]))
    assert first.name.startswith("part-") and first.suffix == ".parquet"
    assert store.stored == {("a", 0), ("b", 0), ("a", 1)}
    again = PartStore(tmp_path / "f", COLUMNS, ("name", "seed"))
    assert again.scan().unreadable == [] and again.stored == store.stored
    table = again.read()
    assert table.num_rows == 3 and table.schema == store.schema()
    assert sorted(table.column("name").to_pylist()) == ["a", "a", "b"]
    # one key column: the keys are its values
    single = PartStore(tmp_path / "g", COLUMNS, ("name",))
    single.write(rows("ab", [0, 0]))
    single.write(rows("c", [0]))
    again = PartStore(tmp_path / "g", COLUMNS, ("name",))
    assert again.scan().duplicate == [] and again.stored == {"a", "b", "c"}
    # read by name alone, the parts of "f" both hold "a": one of them is reported, not counted
    overlapping = PartStore(tmp_path / "f", COLUMNS, ("name",))
    found = overlapping.scan()
    assert len(found.duplicate) == 1 and overlapping.stored in ({"a"}, {"a", "b"})


def test_a_key_is_written_once(tmp_path):
    store = PartStore(tmp_path, COLUMNS, ("name", "seed"))
    store.write(rows("a", [0]))
    for bad in (rows("a", [0]), rows("bb", [1, 1])):
        with pytest.raises(RuntimeError, match="already stored"):
            store.write(bad)
    with pytest.raises(ValueError, match="empty"):
        store.write(rows("", []))
    assert len(store.parts()) == 1 and not list(tmp_path.glob(".*"))


def test_torn_parts_are_set_aside_and_only_own_temporary_files_deleted(tmp_path):
    store = PartStore(tmp_path, COLUMNS, ("name",))
    good = store.write(rows("ab", [0, 1]))
    torn = store.write(rows("c", [0]))
    torn.write_bytes(torn.read_bytes()[:40])
    torn_bytes = torn.read_bytes()
    tmp = tmp_path / f".part-{'e' * 32}.parquet.tmp"  # left by a killed write
    tmp.write_bytes(b"half")
    mine = tmp_path / ".part-mine.parquet.tmp"  # not a name this store gives
    mine.write_bytes(b"user")
    other = tmp_path / "notes.txt"
    other.write_text("mine")
    found = store.scan()
    assert found.unreadable == [torn] and found.duplicate == found.foreign == []
    assert store.stored == {"a", "b"}
    with pytest.warns(StoreWarning, match="cannot be read"):
        assert store.read().num_rows == 2  # an unreadable part is left out, and said so
    with pytest.warns(StoreWarning, match="set aside"):
        store.set_aside(found)
    store.clean()
    assert store.parts() == [good] and not tmp.exists() and mine.exists() and other.exists()
    assert (tmp_path / SET_ASIDE / torn.name).read_bytes() == torn_bytes  # kept as it was
    assert pq.read_table(good).num_rows == 2


def test_copies_are_found_and_read_once_and_foreign_files_named(tmp_path):
    store = PartStore(tmp_path, COLUMNS, ("name",))
    first = store.write(rows("ab", [0, 1]))
    copy = tmp_path / f"part-{'f' * 32}.parquet"
    copy.write_bytes(first.read_bytes())
    pq.write_table(pq.read_table(first).drop(["name"]), tmp_path / "part-x.parquet")
    found = store.scan()
    assert found.duplicate == [max(first, copy)] and store.stored == {"a", "b"}
    assert [(p.name, why) for p, why in found.foreign] == [
        ("part-x.parquet", "it has no 'name' column")
    ]
    with pytest.warns(StoreWarning) as seen:
        assert store.read().num_rows == 2
    assert len(seen) == 2


def test_the_lock_is_exclusive_and_released(tmp_path):
    lock = StoreLock(tmp_path, "results")
    lock.check_free()  # no lock file yet: free, and none created
    assert not (tmp_path / LOCK).exists()
    with lock:
        assert (tmp_path / LOCK).exists() and lock.fd is not None
        with pytest.raises(ConfigError, match=r"results='.*': in use by another running sweep"):
            StoreLock(tmp_path, "results").acquire()
        with pytest.raises(ConfigError, match="in use"):
            StoreLock(tmp_path).check_free()
    assert lock.fd is None
    StoreLock(tmp_path).check_free()
    StoreLock(tmp_path).acquire().release()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_child_does_not_hold_the_lock(tmp_path):
    lock = StoreLock(tmp_path).acquire()
    answer_r, answer_w = os.pipe()  # child -> parent
    done_r, done_w = os.pipe()  # parent -> child
    pid = os.fork()
    if pid == 0:  # the child: is the lock's descriptor still the lock file?
        try:
            same = os.readlink(f"/proc/self/fd/{lock.fd}") == str(lock.path)
        except OSError:
            same = False
        os.write(answer_w, b"1" if same else b"0")
        os.read(done_r, 1)  # stay alive until the parent has checked the lock
        os._exit(0)
    try:
        assert os.read(answer_r, 1) == b"0"
        lock.release()
        StoreLock(tmp_path).acquire().release()  # free while the child lives
    finally:
        os.write(done_w, b"x")
        os.waitpid(pid, 0)
        for fd in (answer_r, answer_w, done_r, done_w):
            os.close(fd)
