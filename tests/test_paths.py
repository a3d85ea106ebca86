"""sysid/paths.py: regular files only, bounded size and inflation, a memory budget, contained paths."""

from __future__ import annotations

import gzip
import os
from pathlib import Path

import pytest

from sysid.errors import DatasetError, FileFormatError, InputError
from sysid.paths import (
    DEFAULT_MAX_INPUT_BYTES,
    check_allocation,
    check_input,
    inside,
    max_input_bytes,
    memory_budget,
    read_input_bytes,
    shown,
)


def test_only_regular_files_are_inputs_and_a_fifo_never_blocks(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo")  # no writer: open() would block forever; stat() does not
    with pytest.raises(FileFormatError, match="pipe or FIFO.*regular file"):
        check_input(tmp_path / "fifo", what="log")
    with pytest.raises(DatasetError, match="device"):
        check_input("/dev/zero", error=DatasetError)  # the reader's own error class
    os.symlink("loop", tmp_path / "loop")
    with pytest.raises(FileFormatError, match="points to itself"):
        read_input_bytes(tmp_path / "loop")
    with pytest.raises(FileFormatError, match="is a folder"):
        check_input(tmp_path)
    assert check_input(tmp_path, folder_ok=True) == tmp_path
    with pytest.raises(FileFormatError, match="no such file"):
        check_input(tmp_path / "absent")


def test_the_size_limit_is_checked_before_reading_and_overridable(tmp_path: Path, monkeypatch) -> None:
    assert max_input_bytes() == DEFAULT_MAX_INPUT_BYTES == 1 << 30
    sparse = tmp_path / "sparse.csv"
    with open(sparse, "wb") as stream:
        stream.truncate(2 * 1024**3)  # the 2 GB sparse CSV: refused from its size, nothing read
    with pytest.raises(FileFormatError, match="2,147,483,648 bytes, above the input limit.*SYSID_MAX_INPUT_BYTES"):
        read_input_bytes(sparse)
    small = tmp_path / "small.csv"
    small.write_bytes(b"x" * 101)
    monkeypatch.setenv("SYSID_MAX_INPUT_BYTES", "100")
    with pytest.raises(FileFormatError, match="101 bytes"):
        read_input_bytes(small)
    monkeypatch.setenv("SYSID_MAX_INPUT_BYTES", "1e3")
    assert read_input_bytes(small) == b"x" * 101
    monkeypatch.setenv("SYSID_MAX_INPUT_BYTES", "lots")
    with pytest.raises(InputError, match="SYSID_MAX_INPUT_BYTES=lots"):
        max_input_bytes()


def test_a_gzip_bomb_is_stopped_at_the_limit_not_inflated_whole(tmp_path: Path, monkeypatch) -> None:
    bomb = tmp_path / "bomb.csv.gz"
    with gzip.open(bomb, "wb", compresslevel=9) as stream:  # 4 MB of zeros in ~4 kB
        stream.write(b"0" * (4 << 20))
    assert bomb.stat().st_size < 20_000
    monkeypatch.setenv("SYSID_MAX_INPUT_BYTES", str(1 << 20))
    with pytest.raises(FileFormatError, match="inflates to more than 1,048,576 bytes"):
        read_input_bytes(bomb, gunzip=True)
    monkeypatch.setenv("SYSID_MAX_INPUT_BYTES", str(5 << 20))
    assert read_input_bytes(bomb, gunzip=True) == b"0" * (4 << 20)
    bomb.write_bytes(bomb.read_bytes()[:-20])  # cut before its end marker
    with pytest.raises(FileFormatError, match="damaged gzip"):
        read_input_bytes(bomb, gunzip=True)
    two = tmp_path / "two.gz"  # concatenated members (gzip a b > two.gz) are one stream
    two.write_bytes(gzip.compress(b"a,b\n") + gzip.compress(b"1,2\n"))
    assert read_input_bytes(two, gunzip=True) == b"a,b\n1,2\n"


def test_an_allocation_above_the_memory_budget_is_refused_first(monkeypatch) -> None:
    assert memory_budget() > 0
    monkeypatch.setenv("SYSID_MEMORY_BUDGET_BYTES", "1e6")
    check_allocation(1e6, "a grid", "give a lower --rate")
    with pytest.raises(InputError, match="a grid: .* GiB, above the memory budget.*give a lower --rate"):
        check_allocation(1e6 + 1, "a grid", "give a lower --rate")
    with pytest.raises(InputError, match="memory budget"):
        check_allocation(float("inf"), "a grid", "fix")


def test_paths_named_inside_an_input_stay_inside_its_folder(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    (bag / "sub").mkdir(parents=True)
    assert inside(bag, "a.mcap") and inside(bag, "sub/../a.mcap") and inside(bag, bag / "sub")
    assert not inside(bag, "/etc/passwd") and not inside(bag, "../x.mcap") and not inside(bag, "../bag2/x")
    os.symlink("/etc/passwd", bag / "link.mcap")  # a link pointing out is outside
    assert not inside(bag, "link.mcap")
    os.symlink("loop", bag / "loop")
    assert not inside(bag, "loop")


def test_echoed_input_is_capped_and_printable() -> None:
    assert shown("\0" * 50_000_000) == "?" * 57 + "..."
    assert shown("short") == "short" and len(shown("x" * 1000, 400)) == 400
