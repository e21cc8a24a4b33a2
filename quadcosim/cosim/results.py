"""Result files: every file written under a temporary name and moved into place (an interrupted run leaves no
half-written file), JSON, and reading back a time-series CSV (the time series itself is written by cosim.sink)."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FolderBusy, ResultWriteError, UsageError


def atomic_write_bytes(path: Path, data: bytes, parents: bool = True) -> None:
    """`path` holds `data` whole or is left as it was; `parents`: create the missing folders above it."""
    if parents:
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


def json_bytes(obj: Any) -> bytes:
    """The bytes atomic_write_json writes for `obj` (strict JSON, indented, one newline at the end)."""
    return (json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n").encode()


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, json_bytes(obj))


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
# A folder is quadcosim's only when its manifest.json is a JSON object whose MARKER key names the folder's kind
# (never by the names of the files in it): a run's result folder ("run"), a study folder of `quadcosim reproduce`
# ("study"), a sweep's folder ("sweep"), or a folder being written ("stage", with the writer's pid).
MARKER = "quadcosim"
FOLDER_FORMAT = 1
KINDS = ("run", "study", "sweep", "stage", "compare", "cache")
_MAX_LISTED = 12  # foreign entries named in a refusal (the walk stops after a few more)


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


def remove_tree(path: Path) -> None:
    """Remove a file, a symlink (never what it points to) or a folder with everything in it; quiet if absent. A
    folder's manifest goes last, so that a kill meanwhile leaves a folder still marked as quadcosim's (or an empty
    one), which clean_leftovers removes later, never an unmarked half folder it must leave alone as a user's."""
    import shutil

    if not (path.is_dir() and not path.is_symlink()):
        path.unlink(missing_ok=True)
        return
    try:
        entries = [e for e in os.scandir(path) if e.name != MANIFEST]
    except OSError:
        entries = []
    for entry in entries:
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
    with contextlib.suppress(OSError):
        os.unlink(path / MANIFEST)
    shutil.rmtree(path, ignore_errors=True)


_OUR_TEMPORARY = re.compile(r"\..+\.tmp\d+")  # atomic_write_bytes's file being written: .<name>.tmp<pid>


def _ours_unmarked(path: Path) -> bool:
    """A folder without our manifest that a kill can leave of one of ours: empty, or holding only a file atomic_write
    was writing (its manifest, between the folder's mkdir and the manifest's rename)."""
    try:
        names = os.listdir(path)
    except OSError:
        return False
    return all(_OUR_TEMPORARY.fullmatch(n) and (path / n).is_file() for n in names)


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


def folder_manifest(path: Path) -> dict | None:
    """The manifest of a folder quadcosim wrote (its MARKER key one of KINDS, a known format), or None."""
    try:
        with open(path / MANIFEST, encoding="utf-8") as f:
            man = json.loads(f.read(1 << 24))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(man, dict) or man.get(MARKER) not in KINDS:
        return None
    version = man.get("format")
    if not (isinstance(version, int) and 1 <= version <= FOLDER_FORMAT):
        return None
    return man


def write_folder_manifest(path: Path, kind: str, **fields: Any) -> dict:
    """Write (atomically) the manifest that makes `path` a quadcosim folder of `kind`; returns it."""
    man = {MARKER: kind, "format": FOLDER_FORMAT, **fields}
    atomic_write_json(path / MANIFEST, man)
    return man


def update_folder_manifest(path: Path, **fields: Any) -> dict:
    """Change some fields of the manifest of a quadcosim folder `path` (written atomically); returns it."""
    man = folder_manifest(path)
    if man is None:
        raise ValueError(f"{path}: not a folder quadcosim wrote (no manifest of ours)")
    man.update(fields)
    atomic_write_json(path / MANIFEST, man)
    return man


def foreign_entries(path: Path, kind: str) -> list[str]:
    """What in the folder `path` quadcosim did not write as a folder of `kind` (paths relative to it; at most a few
    more than _MAX_LISTED). Without a manifest of that kind, every entry is foreign. With one, the files it lists
    (`files`), the subfolders it owns as a whole (`folders`), subfolders with a manifest of their own and the
    manifest itself are not."""
    try:
        names = sorted(os.listdir(path))
    except OSError:
        return []
    man = folder_manifest(path)
    if not names or man is None or man[MARKER] != kind:
        return names
    files, folders = set(man.get("files") or ()), set(man.get("folders") or ())
    foreign: list[str] = []
    for top, dirs, leaves in os.walk(path):
        rel = os.path.relpath(top, path)
        prefix = "" if rel == "." else rel + "/"
        kept = []
        for d in sorted(dirs):
            full = os.path.join(top, d)
            if os.path.islink(full):
                leaves.append(d)  # a symlink is an entry of its own, never followed
            elif prefix + d not in folders and folder_manifest(Path(full)) is None:
                kept.append(d)
        dirs[:] = kept
        for f in sorted(leaves):
            name = prefix + f
            if name != MANIFEST and name not in files:
                foreign.append(name)
        if len(foreign) > _MAX_LISTED:
            break
    return foreign


def _listing(entries: list[str]) -> str:
    shown = ", ".join(repr(e) if len(e) <= 60 else repr(e[:50] + "...") for e in entries[:_MAX_LISTED])
    more = f" and more ({len(entries) - _MAX_LISTED}+ not shown)" if len(entries) > _MAX_LISTED else ""
    return shown + more


_WHAT = {
    "run": "a run replaces its folder as a whole and would delete them",
    "study": "the study writes and replaces its runs, figures and report there",
    "sweep": "the sweep writes its record and summary there",
    "compare": "compare writes and replaces its results, figures and report there",
    "cache": "compare keeps the built-in controllers' results there",
}


def check_out_dir(target: Path, option: str = "--out", kind: str = "run") -> None:
    """Refuse (UsageError, naming `option`) a target that is a file, lies under a file or in a read-only folder, or
    is a folder that holds anything that is not quadcosim's own folder of `kind` (listed in the message). Every command
    that writes a folder calls this before it writes anything."""
    _check_path(target, option, folder=True)
    if target.is_dir():
        parent = target.absolute().parent
        if not os.access(target, os.W_OK | os.X_OK) or not os.access(parent, os.W_OK | os.X_OK):
            raise UsageError(f"{option} {target}: the folder or its parent is read-only")
        foreign = foreign_entries(target, kind)
        if foreign:
            raise UsageError(
                f"{option} {target}: the folder holds what quadcosim did not write there ({_listing(foreign)}); "
                f"{_WHAT[kind]}: choose a new or empty folder"
            )


def check_out_file(target: Path, option: str, ours: Any, what: str) -> None:
    """Refuse (UsageError) an output file that is a folder, lies under a file or in a read-only folder, or exists
    and is not a file quadcosim wrote (`ours(path)` says whether it is; `what` names such a file)."""
    _check_path(target, option, folder=False)
    if target.exists() or target.is_symlink():
        if target.is_symlink() or not ours(target):
            raise UsageError(
                f"{option} {target}: the file exists and is not {what} written by quadcosim (it would be replaced): "
                "choose another name"
            )


def _check_path(target: Path, option: str, folder: bool) -> None:
    """A path without control characters, of the right kind if it exists (a folder, or not one), whose nearest
    existing ancestor is a writable folder."""
    text = str(target)
    if any(ord(ch) < 32 for ch in text):
        raise UsageError(f"{option} {text[:80]!r}: a control character or NUL in the path")
    if folder and target.exists() and not target.is_dir():
        raise UsageError(f"{option} {target}: exists and is not a folder")
    if not folder and target.is_dir():
        raise UsageError(f"{option} {target}: is a folder; give a file name")
    parent = target.absolute().parent
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise UsageError(f"{option} {target}: {p} is a file, not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise UsageError(f"{option} {target}: cannot create files in {p} (read-only or no write permission)")
            break


def read_manifest(path: Path) -> dict | None:
    """The manifest of a complete run's result folder, or None if the folder is absent, incomplete, altered or not
    one quadcosim wrote."""
    man = folder_manifest(path)
    if man is None or man[MARKER] != "run" or man.get("complete") is not True:
        return None
    try:
        for name, size in man["files"].items():
            if (path / name).stat().st_size != size:
                return None
    except (OSError, KeyError, TypeError, AttributeError, ValueError):
        return None
    return man


_HELD_LOCKS: set[int] = set()  # the lock descriptors this process holds (a forked child closes its copies)


def _close_inherited_locks() -> None:
    """In a forked child (the writer helper): close the copies of the parent's lock descriptors. An flock belongs to
    the open file, which the child shares: without this a helper that outlives a killed run would keep its folder
    locked. The lock belongs to the run."""
    for fd in list(_HELD_LOCKS):
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD_LOCKS.clear()


os.register_at_fork(after_in_child=_close_inherited_locks)


class FolderLock:
    """`<target>.lock` beside the target: an exclusive flock (released by the kernel when the holding process dies;
    forked children do not hold it) and the holder's pid inside (for the message). A second holder is refused with
    `FolderBusy`; an existing `<target>.lock` that is not a lock of quadcosim's (a pid or nothing) is refused with
    `UsageError` and left alone."""

    def __init__(self, target: Path, option: str = "--out") -> None:
        self.target = target
        self.option = option
        self.path = target.with_name(target.name + ".lock")
        self.fd: int | None = None

    def acquire(self) -> None:
        import fcntl

        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                content = os.read(fd, 65)
            except OSError:
                content = b""
            if not (content.strip().isdigit() and len(content) <= 24 or content == b""):
                os.close(fd)
                raise UsageError(
                    f"{self.option} {self.target}: {self.path} exists and is not a lock file of quadcosim "
                    f"(it would be overwritten): move it away or choose another {self.option}"
                )
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = content.decode("ascii", "replace").strip() or "?"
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
            _HELD_LOCKS.add(fd)
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            except OSError:  # a full disk: the lock holds all the same (the pid is only for the message)
                pass
            return
        raise FolderBusy(f"{self.target}: cannot take the lock {self.path}")  # pragma: no cover

    def release(self) -> None:
        if self.fd is not None and self.fd not in _HELD_LOCKS:  # a forked child: the lock is its parent's
            self.fd = None
        if self.fd is not None:
            try:
                self.path.unlink(missing_ok=True)
            finally:
                _HELD_LOCKS.discard(self.fd)
                os.close(self.fd)
                self.fd = None


def clean_leftovers(target: Path) -> list[Path]:
    """Remove the sibling folders `<target>.tmp-<pid>-*` and `<target>.old-<pid>-*` that quadcosim wrote (each has
    a manifest of ours, or is what a kill leaves of one: empty, or holding only the manifest being written) for
    processes that are gone; an `.old-` folder is moved back when the target is missing (a
    kill between the two renames of a commit). Anything else of those names is left alone. Returns what was removed
    or restored."""
    done: list[Path] = []
    parent = target.parent
    if not parent.is_dir():
        return done
    name = target.name
    with os.scandir(parent) as entries:  # one pass over the parent (a glob per marker read /tmp twice, slowly)
        names = sorted(e.name for e in entries if e.name.startswith(name))
    for marker in (".old-", ".tmp-"):
        for p in (parent / n for n in names if n.startswith(name + marker)):
            pid = _pid_of(p.name[len(name) :], marker)
            if pid is None or pid_alive(pid) or p.is_symlink() or not p.is_dir():
                continue
            if folder_manifest(p) is None and not _ours_unmarked(p):
                continue
            if marker == ".old-" and not target.exists() and read_manifest(p) is not None:
                os.replace(p, target)
            else:
                remove_tree(p)
            done.append(p)
    return done


def open_marked_folder(target: Path, kind: str, option: str = "--out", **manifest: Any) -> FolderLock:
    """Check `target` (check_out_dir: new, empty, or quadcosim's folder of `kind` holding only what its manifest lists),
    create it, take its lock and mark it as a folder of `kind` (the `manifest` fields) if it is not yet; the lock,
    taken (the caller releases it). A second writer is refused here, before it does anything (FolderBusy)."""
    check_out_dir(target, option, kind)
    target.mkdir(parents=True, exist_ok=True)
    lock = FolderLock(target, option)
    lock.acquire()
    try:
        if folder_manifest(target) is None:
            write_folder_manifest(target, kind, **manifest)
    except BaseException:
        lock.release()
        raise
    return lock


def remove_stale_lock(target: Path) -> bool:
    """Remove `<target>.lock` when no process holds it and the pid in it is gone (a SIGKILL leaves the file; the lock
    itself, an flock, went with the process); a lock that is held, or a file that is not a lock of ours, stays."""
    import fcntl

    path = target.with_name(target.name + ".lock")
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return False
    try:
        content = os.read(fd, 65)
        if not content.strip().isdigit() or pid_alive(int(content)):
            return False
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        path.unlink(missing_ok=True)
        return True
    except OSError:  # held by another process (BlockingIOError) or gone meanwhile
        return False
    finally:
        os.close(fd)


def stage_folder(beside: Path, option: str = "--out") -> Path:
    """A fresh folder `<beside>.tmp-<pid>-<random>` marked as a folder being written by this process (a manifest of
    kind "stage"), so that a later start may remove it once this process is gone."""
    import secrets

    path = beside.with_name(f"{beside.name}.tmp-{os.getpid()}-{secrets.token_hex(8)}")
    path.mkdir()
    try:
        write_folder_manifest(path, "stage", pid=os.getpid(), target=beside.name)
    except BaseException:  # a full disk: no unmarked folder left behind
        remove_tree(path)
        raise
    return path


def _preparation_error(exc: OSError, target: Path, usage: str) -> ResultWriteError | UsageError:
    """What to raise when preparing the folder `target` failed with `exc`: ResultWriteError when the disk or the quota
    is full (the target is left as it was), else UsageError with the message `usage`."""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return ResultWriteError(f"cannot write the results into {target}: {exc.strerror}; {target} is left as it was")
    return UsageError(usage)


class ResultFolder:
    """Writes one run into a fresh sibling `<target>.tmp-<pid>-<random>/` and replaces the target as a whole in
    `commit()`: the target holds the previous complete run until then, and never a mix of two.

        with ResultFolder(out) as rf:
            write files into rf.path
            rf.commit()           # manifest written, then the swap; without it the temporary is removed

    The target must be new, empty or a run's result folder holding nothing but what its manifest lists
    (check_out_dir). The swap renames the old folder aside, the new one in, and removes the old one (a kill between
    the two renames leaves no target; the next start moves the old one back). `QUADCOSIM_COMMIT_DELAY` (seconds)
    waits between the two renames, for the fault-injection tests."""

    def __init__(self, target: Path, option: str = "--out") -> None:
        self.target = Path(target)
        self.option = option
        self.lock = FolderLock(self.target, option)
        self.path = self.target  # the staging folder once entered
        self.run_id = ""
        self.committed = False

    def __enter__(self) -> ResultFolder:
        check_out_dir(self.target, self.option, "run")
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            self.lock.acquire()
        except OSError as exc:
            raise _preparation_error(exc, self.target, f"{self.option} {self.target}: {exc.strerror} ({exc.filename})") from None
        try:
            clean_leftovers(self.target)
            try:
                self.path = stage_folder(self.target)
            except OSError as exc:
                why = f"{self.option} {self.target}: cannot create a folder beside it: {exc.strerror}"
                raise _preparation_error(exc, self.target, why) from None
            self.run_id = self.path.name.rpartition("-")[2]
        except BaseException:
            self.lock.release()
            raise
        return self

    def commit(self, extra: dict | None = None) -> None:
        """Write the manifest (every file with its size) and swap the staging folder in place of the target. A target
        that meanwhile received files of someone else's is not replaced: ResultWriteError, the new run left staged."""
        files = {
            p.relative_to(self.path).as_posix(): p.stat().st_size
            for p in sorted(self.path.rglob("*"))
            if p.is_file() and p.relative_to(self.path).as_posix() != MANIFEST
        }
        write_folder_manifest(self.path, "run", complete=True, run_id=self.run_id, pid=os.getpid(), files=files, **(extra or {}))
        _fsync_dir(self.path)
        old = None
        if self.target.exists():
            foreign = foreign_entries(self.target, "run")
            if foreign:
                self.committed = True  # keep the new run where it is
                raise ResultWriteError(
                    f"{self.target} received files during the run ({_listing(foreign)}): it was not replaced; "
                    f"the new run is in {self.path}"
                )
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
            remove_tree(old)

    def __exit__(self, *exc: object) -> None:
        try:
            if not self.committed:
                remove_tree(self.path)
        finally:
            self.lock.release()
