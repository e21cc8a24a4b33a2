"""Deterministic FMU archives: fixed timestamps and modes, so the same files give byte-identical FMUs."""

from __future__ import annotations

import zipfile
from pathlib import Path

ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip entry can hold: no build date in the archive


def zip_write(zf: zipfile.ZipFile, arcname: str, data: bytes, executable: bool = False) -> None:
    """One deflated entry with the fixed date and mode 0644 (0755 for binaries)."""
    info = zipfile.ZipInfo(arcname, date_time=ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    zf.writestr(info, data)


def write_fmu(dest: Path, files: dict[str, tuple[bytes, bool]]) -> None:
    """`dest` from {archive name: (data, executable)}, entries sorted, written beside it and moved into place."""
    tmp_dest = dest.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp_dest, "w") as zf:
        for arc in sorted(files):
            data, exe = files[arc]
            zip_write(zf, arc, data, exe)
    tmp_dest.replace(dest)
