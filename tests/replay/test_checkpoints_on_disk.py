"""A replay's checkpoints keep their bytes in a file, not in memory (issue 18: a replay's
memory flat in the capture's length): an unlinked temporary file while indexing, the
cache file on a second open; a cache cut short or damaged is no cache; no temporary file
(or a full disk) keeps them in memory; closing the player lets the file go."""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import threading
from pathlib import Path

import pytest
from replay_sessions import Live

from fap_console.capture.records import read_capture
from fap_console.config import ConsoleConfig
from fap_console.replay import index as index_module
from fap_console.replay.checkpoints import CheckpointStore, StoreClosed
from fap_console.replay.engine import ReplayEngine
from fap_console.replay.index import cache_path
from fap_console.replay.player import Player
from fap_console.replay.source import CaptureSource

EVERY = 0.005
"""A checkpoint at every pause of the short bench session: many of them to read back."""
KEPT = (5, 10)


def opened(path: Path) -> Player:
    return Player(CaptureSource.open(path), ConsoleConfig(), every=EVERY, kept=KEPT)


def seeks_as_played(player: Player, path: Path) -> None:
    """Each seek back (a checkpoint restored) shows what playing there from the start does."""
    records = list(read_capture(path))
    span = player.end - player.start
    for k in range(1, 12):
        target = player.start + span * k / 12
        player.seek(player.end)
        player.seek(target)
        played = ReplayEngine(ConsoleConfig(), capture_path=str(path), kept=KEPT)
        played.feed(r for r in records if r.t <= target)
        played.advance(target)
        assert player.index.checkpoint_for(target) is not None
        a, b = player.snapshot(), played.snapshot()
        assert dataclasses.replace(a, seq=0) == dataclasses.replace(b, seq=0), k


def cached_inode(path: Path) -> int:
    return cache_path(path).stat().st_ino


def test_the_checkpoints_bytes_are_in_a_file_that_leaves_nothing_behind(
    bench_capture: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    player = opened(bench_capture)
    store = player.index.store
    assert store is not None and not store.in_memory
    cps = player.index.checkpoints
    assert len(cps) >= 5
    # Every byte of the cores is in the store's file, none in the checkpoints.
    assert store.length == sum(n for _, n in (cp.core for cp in cps)) > 5 * 1000
    assert all(not isinstance(v, bytes) for cp in cps for v in vars(cp.state).values())
    # While the file is open and full: no name of it anywhere (a kill -9 leaves nothing).
    assert os.listdir(tmp) == []
    assert os.listdir(cache_path(bench_capture).parent) == [cache_path(bench_capture).name]
    seeks_as_played(player, bench_capture)
    player.close()
    assert store.closed


def test_a_second_open_reads_the_checkpoints_from_the_cache_even_once_it_is_rewritten(
    bench_capture: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = opened(bench_capture)
    first.close()
    cached = cache_path(bench_capture)
    assert cached.stat().st_size > first.index.checkpoints[-1].core[0]

    def no_index(*_: object, **__: object) -> None:
        raise AssertionError("indexed again")

    with monkeypatch.context() as m:
        m.setattr(index_module.Indexer, "run", no_index)
        again = opened(bench_capture)
    assert again.index.store is not None and not again.index.store.in_memory
    # Another process indexes the file again meanwhile: it replaces the cache's name.
    other = cached.with_suffix(".other")
    other.write_bytes(b"\0" * cached.stat().st_size)
    os.replace(other, cached)
    seeks_as_played(again, bench_capture)
    again.close()


@pytest.mark.parametrize("damage", ["cut short", "a byte changed", "a byte more"])
def test_a_damaged_cache_is_no_cache(bench_capture: Path, damage: str) -> None:
    opened(bench_capture).close()
    cached = cache_path(bench_capture)
    data = bytearray(cached.read_bytes())
    if damage == "cut short":
        del data[-100:]  # in the checkpoints' region, after the index's pickle
    elif damage == "a byte changed":
        data[-100] ^= 0x01
    else:
        data += b"\0"
    cached.write_bytes(bytes(data))
    before = cached_inode(bench_capture)
    player = opened(bench_capture)  # indexed again, and cached again
    assert player.index.done and player.failure is None
    assert cached_inode(bench_capture) != before
    seeks_as_played(player, bench_capture)
    player.close()
    again = opened(bench_capture)  # the cache made again is whole
    seeks_as_played(again, bench_capture)
    again.close()


def test_with_no_temporary_file_the_checkpoints_are_held_in_memory(
    bench_capture: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A temporary directory and a state directory that cannot be made (a path through a
    # file: refused even to root, as a read-only or missing /tmp would be).
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setattr(tempfile, "tempdir", str(blocked / "tmp"))
    monkeypatch.setenv("XDG_STATE_HOME", str(blocked / "state"))
    player = opened(bench_capture)
    store = player.index.store
    assert store is not None and store.in_memory and store.length > 0
    assert player.index.done and player.failure is None
    seeks_as_played(player, bench_capture)
    player.close()


def test_a_full_disk_moves_the_checkpoints_to_memory() -> None:
    store = CheckpointStore(file=Path("/dev/full").open("r+b"))  # noqa: SIM115 - the store's
    chunks = [bytes([k]) * (1000 + k) for k in range(5)]
    refs = [store.put(c) for c in chunks]
    assert store.in_memory
    assert [store.get(r) for r in refs] == chunks
    store.close()


def test_a_store_is_read_while_it_is_written() -> None:
    store = CheckpointStore()
    published: list[tuple[tuple[int, int], bytes]] = []
    done = threading.Event()

    def write() -> None:
        for k in range(3000):
            data = os.urandom(64 + k % 200)
            published.append((store.put(data), data))
        done.set()

    writer = threading.Thread(target=write)
    writer.start()
    read = 0
    while not done.is_set() or read < len(published):
        for ref, data in published[read:]:
            assert store.get(ref) == data
            read += 1
    writer.join()
    assert read == 3000 and not store.in_memory
    store.close()
    with pytest.raises(StoreClosed):
        store.get(published[0][0])


def test_a_closed_player_lets_its_checkpoints_go_and_its_threads_end_quietly(
    bench_session: Live, tmp_path: Path
) -> None:
    path = tmp_path / "b.jsonl"
    shutil.copy(bench_session.path, path)
    raised: list[BaseException | None] = []
    hook = threading.excepthook
    threading.excepthook = lambda args: raised.append(args.exc_value)
    try:
        for closed_at in range(6):
            player = Player(
                CaptureSource.open(path), ConsoleConfig(), background=True, every=EVERY, kept=KEPT
            )
            player.go()
            for k in range(closed_at):  # seeks under way as it closes
                player.request_seek(player.start + k * 0.1)
            player.close()
            for thread in player._threads:
                thread.join(10)
                assert not thread.is_alive(), thread.name
            assert player.index.store is not None and player.index.store.closed
            assert player.failure is None
    finally:
        threading.excepthook = hook
    assert raised == []
