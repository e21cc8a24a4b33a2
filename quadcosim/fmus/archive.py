"""Deterministic FMU archives: fixed timestamps and modes, so the same files give byte-identical FMUs."""

from __future__ import annotations

import zipfile

ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip entry can hold: no build date in the archive


def zip_write(zf: zipfile.ZipFile, arcname: str, data: bytes, executable: bool = False) -> None:
    """One deflated entry with the fixed date and mode 0644 (0755 for binaries)."""
    info = zipfile.ZipInfo(arcname, date_time=ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    zf.writestr(info, data)
