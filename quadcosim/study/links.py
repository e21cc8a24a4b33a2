"""One copy of each file the study's runs write twice: two runs whose trajectories agree bit for bit (the
paper-literal runs at Gamma = 5 and 15, where theta_min = -5 never binds, against the Gamma runs) write the same
time series, analysis and figures; `link_identical` makes the later file a hard link to the earlier one, so the
folder holds its bytes once and every reader still finds every file where it was."""

from __future__ import annotations

import filecmp
import os
from collections import defaultdict
from pathlib import Path

LINK_MIN = 4096  # bytes: smaller files (manifests, metrics) are not worth a link


def _same_size_groups(folder: Path) -> list[list[Path]]:
    """The files under `folder` of at least LINK_MIN bytes, grouped by size (groups of two or more), in path order."""
    by_size: dict[int, list[Path]] = defaultdict(list)
    for path in sorted(folder.rglob("*")):
        if path.is_file() and not path.is_symlink() and not path.name.startswith("."):
            size = path.stat().st_size
            if size >= LINK_MIN:
                by_size[size].append(path)
    return [group for group in by_size.values() if len(group) > 1]


def _link(first: Path, path: Path) -> bool:
    """Replace `path` by a hard link to `first` (atomically: a link under a temporary name, moved over it); False,
    the copy kept, where the file system has no hard links."""
    tmp = path.with_name(f".{path.name}.link{os.getpid()}")
    try:
        os.link(first, tmp)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        return False
    return True


def link_identical(folder: Path) -> int:
    """Hard-link every file under `folder` whose bytes equal an earlier file's (path order) to that file; the bytes
    saved. Files already linked count as saved too (a resumed study)."""
    saved = 0
    for group in _same_size_groups(folder):
        kept: list[Path] = []
        for path in group:
            first = next((k for k in kept if os.path.samefile(k, path) or filecmp.cmp(k, path, shallow=False)), None)
            if first is None:
                kept.append(path)
            elif os.path.samefile(first, path) or _link(first, path):
                saved += path.stat().st_size
    return saved
