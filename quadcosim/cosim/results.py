"""Result files: every file written under a temporary name and moved into place (an interrupted run leaves no
half-written file), JSON, and reading back a time-series CSV (the time series itself is written by cosim.sink)."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import Any

import numpy as np


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a failed write leaves neither a temporary nor a partial file
        raise


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n").encode())


def read_csv(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    """(names, units, data) of a time-series CSV written by cosim.sink.CsvSink; data column 0 is time."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split(",")
    names, units = [], []
    for h in header:
        name, _, unit = h.rpartition(" [")
        names.append(name)
        units.append(unit.rstrip("]"))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return names, units, data


# -- result folders: one complete run or nothing, never a mix ------------------------------------------------

MANIFEST = "manifest.json"
# Files a result folder written before manifests existed may hold (such a folder may be replaced as a whole).
_LEGACY = (".csv", ".json", ".png", ".svg", ".parquet", ".npz", ".md", ".html")


def pid_alive(pid: int) -> bool:
    """Whether a process with this pid exists (signal 0; a process of another user counts as alive)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _pid_of(name: str, marker: str) -> int | None:
    """The pid in a sibling temporary's name `<target><marker><pid>-<random>`, or None."""
    pid, sep, _ = name.partition(marker)[2].partition("-")
    return int(pid) if sep and pid.isdigit() else None


def _rmtree(path: Path) -> None:
    import shutil

    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def check_out_dir(target: Path, option: str = "--out") -> None:
    """Refuse (UsageError, naming `option`) a target that is a file, lies under a file or in a read-only folder,
    or holds files that are not a quadcosim result (replacing it would delete them)."""
    from ..errors import UsageError

    if "\0" in str(target) or any(ord(ch) < 32 for ch in str(target)):
        raise UsageError(f"{option} {str(target)!r}: a control character or NUL in the path")
    if target.exists() and not target.is_dir():
        raise UsageError(f"{option} {target}: exists and is not a folder")
    parent = target.absolute().parent
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise UsageError(f"{option} {target}: {p} is a file, not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise UsageError(f"{option} {target}: cannot create files in {p} (read-only or no write permission)")
            break
    if target.is_dir():
        if not os.access(target, os.W_OK | os.X_OK) or not os.access(parent, os.W_OK | os.X_OK):
            raise UsageError(f"{option} {target}: the folder or its parent is read-only")
        if not is_result_folder(target):
            raise UsageError(
                f"{option} {target}: the folder exists and holds files that are not a quadcosim run result "
                f"(no {MANIFEST}); a run replaces its folder as a whole, so choose a new or empty folder"
            )


def is_result_folder(path: Path) -> bool:
    """An empty folder, one with a manifest, or one that holds only result files of an earlier version."""
    entries = list(path.iterdir())
    if not entries or (path / MANIFEST).is_file():
        return True
    return (path / "metrics.json").is_file() and all(e.is_file() and e.name.endswith(_LEGACY) for e in entries)


def read_manifest(path: Path) -> dict | None:
    """The manifest of a complete result folder, or None if the folder is absent, incomplete or altered."""
    try:
        man = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
        for name, size in man["files"].items():
            if (path / name).stat().st_size != size:
                return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return man


class FolderLock:
    """`<target>.lock` beside the target: an exclusive flock (released by the kernel when the holder dies) and the
    holder's pid inside (for the message). A second holder is refused with `FolderBusy`."""

    def __init__(self, target: Path) -> None:
        self.target = target
        self.path = target.with_name(target.name + ".lock")
        self.fd: int | None = None

    def acquire(self) -> None:
        import fcntl

        from ..errors import FolderBusy

        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.read(fd, 64).decode("ascii", "replace").strip() or "?"
                os.close(fd)
                raise FolderBusy(
                    f"{self.target}: another run is writing this folder (process {holder}, lock {self.path}); "
                    "wait until it ends or choose another --out"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the previous holder removed the file between our open and our flock: again
                os.close(fd)
                continue
            self.fd = fd
            try:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            except OSError:  # a full disk: the lock holds all the same (the pid is only for the message)
                pass
            return
        raise FolderBusy(f"{self.target}: cannot take the lock {self.path}")  # pragma: no cover

    def release(self) -> None:
        if self.fd is not None:
            try:
                self.path.unlink(missing_ok=True)
            finally:
                os.close(self.fd)
                self.fd = None


def clean_leftovers(target: Path) -> list[Path]:
    """Remove the sibling temporaries `<target>.tmp-<pid>-*` and `<target>.old-<pid>-*` of processes that are gone;
    an `.old-` folder is moved back when the target is missing (a kill between the two renames of a commit).
    Returns what was removed or restored."""
    done: list[Path] = []
    parent = target.parent
    if not parent.is_dir():
        return done
    for marker in (".old-", ".tmp-"):
        for p in sorted(parent.glob(f"{glob_escape(target.name)}{marker}*")):
            pid = _pid_of(p.name[len(target.name) :], marker)
            if pid is None or pid_alive(pid):
                continue
            if marker == ".old-" and not target.exists() and read_manifest(p) is not None:
                os.replace(p, target)
            else:
                _rmtree(p)
            done.append(p)
    return done


def glob_escape(name: str) -> str:
    import glob

    return glob.escape(name)


class ResultFolder:
    """Writes one run into a fresh sibling `<target>.tmp-<pid>-<random>/` and replaces the target as a whole in
    `commit()`: the target holds the previous complete run until then, and never a mix of two.

        with ResultFolder(out) as rf:
            write files into rf.path
            rf.commit()           # manifest written, then the swap; without it the temporary is removed

    The swap renames the old folder aside, the new one in, and removes the old one (a kill between the two
    renames leaves no target; the next start moves the old one back). `QUADCOSIM_COMMIT_DELAY` (seconds) waits
    between the two renames, for the fault-injection tests."""

    def __init__(self, target: Path, option: str = "--out") -> None:
        self.target = Path(target)
        self.option = option
        self.lock = FolderLock(self.target)
        self.path = self.target  # the staging folder once entered
        self.run_id = ""
        self.committed = False

    def __enter__(self) -> ResultFolder:
        import secrets

        from ..errors import UsageError

        check_out_dir(self.target, self.option)
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            self.lock.acquire()
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                from ..errors import ResultWriteError

                raise ResultWriteError(
                    f"cannot write the results into {self.target}: {exc.strerror}; {self.target} is left as it was"
                ) from None
            raise UsageError(f"{self.option} {self.target}: {exc.strerror} ({exc.filename})") from None
        try:
            clean_leftovers(self.target)
            self.run_id = secrets.token_hex(8)
            self.path = self.target.with_name(f"{self.target.name}.tmp-{os.getpid()}-{self.run_id}")
            try:
                self.path.mkdir()
            except OSError as exc:
                if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                    from ..errors import ResultWriteError

                    raise ResultWriteError(
                        f"cannot write the results into {self.target}: {exc.strerror}; {self.target} is left as it was"
                    ) from None
                raise UsageError(
                    f"{self.option} {self.target}: cannot create {self.path.name} beside it: {exc.strerror}"
                ) from None
        except BaseException:
            self.lock.release()
            raise
        return self

    def commit(self, extra: dict | None = None) -> None:
        """Write the manifest (every file with its size) and swap the staging folder in place of the target."""
        files = {str(p.relative_to(self.path)): p.stat().st_size for p in sorted(self.path.rglob("*")) if p.is_file()}
        man = {"run_id": self.run_id, "pid": os.getpid(), "files": files, **(extra or {})}
        atomic_write_json(self.path / MANIFEST, man)
        _fsync_dir(self.path)
        old = None
        if self.target.exists():
            old = self.target.with_name(f"{self.target.name}.old-{os.getpid()}-{self.run_id}")
            os.replace(self.target, old)
        delay = float(os.environ.get("QUADCOSIM_COMMIT_DELAY", "0") or 0)
        if delay > 0:
            import time

            time.sleep(delay)
        os.replace(self.path, self.target)
        _fsync_dir(self.target.parent)
        self.committed = True
        if old is not None:
            _rmtree(old)

    def __exit__(self, *exc: object) -> None:
        try:
            if not self.committed:
                _rmtree(self.path)
        finally:
            self.lock.release()
