"""quadcosim.study.links: the study folder holds each file its runs write twice once (hard links), every file still
where it was with its bytes."""

from __future__ import annotations

import os
from pathlib import Path

from quadcosim.study.links import LINK_MIN, link_identical


def _write(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def test_identical_files_become_one_and_others_stay_apart(tmp_path: Path) -> None:
    """Two runs' equal time series become one file (one inode, the bytes counted once); a file of the same size with
    other bytes, and small files, keep their own copies; every file reads back as written."""
    same = os.urandom(LINK_MIN * 3)
    other = bytearray(same)
    other[-1] ^= 1
    a = _write(tmp_path / "runs" / "paper_gamma5" / "timeseries.npz", same)
    b = _write(tmp_path / "runs" / "paper_literal_gamma5" / "timeseries.npz", same)
    c = _write(tmp_path / "runs" / "paper_gamma15" / "timeseries.npz", bytes(other))
    small = [_write(tmp_path / "runs" / r / "manifest.json", b"{}") for r in ("paper_gamma5", "paper_literal_gamma5")]
    assert link_identical(tmp_path / "runs") == len(same)
    assert os.path.samefile(a, b) and a.stat().st_nlink == 2
    assert not os.path.samefile(a, c) and c.stat().st_nlink == 1
    assert not os.path.samefile(*small)
    assert a.read_bytes() == b.read_bytes() == same and c.read_bytes() == bytes(other)
    assert not [p for p in tmp_path.rglob(".*")]  # no temporary link left behind


def test_a_second_pass_links_nothing_new_and_counts_what_is_shared(tmp_path: Path) -> None:
    """Run again on a folder already linked (a resumed study), it keeps the one copy and reports the shared bytes."""
    same = os.urandom(LINK_MIN)
    for run in ("a", "b", "c"):
        _write(tmp_path / run / "study_analysis.npz", same)
    assert link_identical(tmp_path) == 2 * len(same)
    inode = (tmp_path / "a" / "study_analysis.npz").stat().st_ino
    assert link_identical(tmp_path) == 2 * len(same)
    assert {(tmp_path / r / "study_analysis.npz").stat().st_ino for r in "abc"} == {inode}


def test_a_missing_folder_links_nothing(tmp_path: Path) -> None:
    """A study whose runs wrote nothing (no runs folder) has nothing to link."""
    assert link_identical(tmp_path / "runs") == 0
