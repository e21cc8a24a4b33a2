"""Serialized FMU states of the Python FMUs: the envelope (format version, model tag, checksum) and the checks of a
state's content against the model that restores it. Plain Python, standard library only (it runs inside the FMUs).

A serialized state is

    MAGIC (8 bytes) | format version (u16) | model name length (u16) | model name | FMU version length (u16) |
    FMU version | payload length (u64) | payload (JSON, UTF-8) | SHA-256 of everything before it (32 bytes)

all integers little-endian. `unseal` refuses, with a `StateRefused` naming what is wrong, anything that is not such
an envelope written by this model and this format version: a truncated or extended blob, a flipped byte anywhere
(the checksum), a state of another model or of another format version, a payload that is no JSON object.
`check_tree` then compares the content with a template (the state a freshly made core reports): the same keys,
the same list lengths (the counts and the indices a core uses), numbers where it has numbers, and finite numbers
where the model needs them.
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
from typing import Any

MAGIC = b"QCSTATE\x00"
FORMAT_VERSION = 1
_DIGEST = 32
_MAX_NAME = 256  # bytes of a model name or an FMU version; a longer field is no envelope of ours
_MAX_TEXT = 4096  # characters of a text value in a state (the reason an instance stopped)


class StateRefused(ValueError):
    """A state that is not one this model can restore; the message says what is wrong."""


def short(value: Any, limit: int = 80) -> str:
    """repr(value), cut to `limit` characters (a message never echoes a long value)."""
    return cut(repr(value), limit)


def cut(text: str, limit: int = 80) -> str:
    """`text` itself, or its start and how long it was when it is longer than `limit` characters."""
    if len(text) <= limit:
        return text
    return f"{text[: max(limit - 24, 8)]}... ({len(text)} characters)"


def seal(model: str, fmu_version: str, payload: dict) -> bytes:
    """The serialized state: `payload` as JSON inside the envelope."""
    body = json.dumps(payload, separators=(",", ":")).encode("utf-8")
    name, version = model.encode("utf-8"), fmu_version.encode("utf-8")
    head = b"".join(
        (
            MAGIC,
            struct.pack("<HH", FORMAT_VERSION, len(name)),
            name,
            struct.pack("<H", len(version)),
            version,
            struct.pack("<Q", len(body)),
        )
    )
    return head + body + hashlib.sha256(head + body).digest()


def unseal(model: str, fmu_version: str, blob: bytes) -> dict:
    """The payload of a serialized state of `model`; StateRefused naming what is wrong otherwise."""
    n = len(blob)
    if blob[:1] == b"{":
        raise StateRefused(
            f"{n} bytes of plain JSON: a state of an earlier version of the FMU (no format version, no checksum); "
            f"this FMU reads state format {FORMAT_VERSION} only"
        )
    if n < len(MAGIC) + 4 or blob[: len(MAGIC)] != MAGIC:
        raise StateRefused(f"{n} bytes that are not a serialized FMU state of {model} (no state header)")
    (version,) = struct.unpack_from("<H", blob, len(MAGIC))
    if version != FORMAT_VERSION:
        raise StateRefused(f"the state has format version {version}; this FMU reads version {FORMAT_VERSION} only")
    name, pos = _field(blob, len(MAGIC) + 2, "model name")
    saved_version, pos = _field(blob, pos, "version")
    if pos + 8 > n:
        raise StateRefused(f"the state is truncated or damaged ({n} bytes; its length field is cut off)")
    (body_len,) = struct.unpack_from("<Q", blob, pos)
    pos += 8
    if pos + body_len + _DIGEST != n:
        expect = pos + body_len + _DIGEST
        raise StateRefused(
            f"the state is truncated or damaged: {n} bytes, its header announces {expect}"
            if expect > n
            else f"the state is damaged: {n} bytes, its header announces {expect} (bytes appended or a length altered)"
        )
    if hashlib.sha256(blob[: pos + body_len]).digest() != blob[pos + body_len :]:
        raise StateRefused(f"the state is damaged: its checksum does not match its {n} bytes")
    saved_model = name.decode("utf-8", "replace")
    if saved_model != model:
        raise StateRefused(f"the state was saved by a {cut(saved_model, 60)} instance, not {model}")
    if saved_version != fmu_version.encode("utf-8"):
        raise StateRefused(
            f"the state was saved by version {cut(saved_version.decode('utf-8', 'replace'), 40)} of {model}, "
            f"this is version {fmu_version}"
        )
    try:
        payload = json.loads(blob[pos : pos + body_len].decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise StateRefused(f"the state's content is not readable: {type(exc).__name__}: {cut(str(exc), 120)}") from None
    if not isinstance(payload, dict):
        raise StateRefused(f"the state's content is a JSON {type(payload).__name__}, not an object")
    return payload


def _field(blob: bytes, pos: int, what: str) -> tuple[bytes, int]:
    """The length-prefixed (u16) field at `pos` and the position after it; StateRefused when it is cut off."""
    if pos + 2 > len(blob):
        raise StateRefused(f"the state is truncated or damaged ({len(blob)} bytes; its {what} field is cut off)")
    (size,) = struct.unpack_from("<H", blob, pos)
    if size > _MAX_NAME or pos + 2 + size > len(blob):
        raise StateRefused(f"the state is truncated or damaged ({len(blob)} bytes; its {what} field is cut off)")
    return blob[pos + 2 : pos + 2 + size], pos + 2 + size


def check_keys(where: str, value: Any, keys: Any) -> None:
    """Refuse `value` unless it is an object with exactly these keys, naming those missing and those unknown."""
    if not isinstance(value, dict):
        raise StateRefused(f"{where} is {short(value, 40)}, not an object")
    if value.keys() != set(keys):
        missing, extra = sorted(set(keys) - value.keys()), sorted(value.keys() - set(keys))
        raise StateRefused(f"{where} lacks {short(missing, 80)} or has unknown entries {short(extra, 80)}")


def is_number(value: Any) -> bool:
    """An int or a float, not a bool (JSON true is no number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_tree(where: str, value: Any, template: Any, finite: bool) -> None:
    """Refuse `value` unless it has the shape of `template`: the same keys, the same list lengths, a number (finite
    if `finite`) where the template has a number. A None in the template is a 3-vector the core sets at its first
    step: None or three numbers there."""
    if template is None:
        if value is None:
            return
        template = [0.0, 0.0, 0.0]
    if isinstance(template, dict):
        check_keys(where, value, template.keys())
        for key, sub in template.items():
            check_tree(f"{where}.{key}", value[key], sub, finite)
        return
    if isinstance(template, (list, tuple)):
        if not isinstance(value, list):
            raise StateRefused(f"{where} is {short(value, 40)}, not a list of {len(template)}")
        if len(value) != len(template):
            raise StateRefused(f"{where} has {len(value)} entries; this {where.split('.')[0]} has {len(template)}")
        for j, (item, sub) in enumerate(zip(value, template, strict=True)):
            check_tree(f"{where}[{j}]", item, sub, finite)
        return
    if not is_number(value):
        raise StateRefused(f"{where} = {short(value, 40)} is not a number")
    try:
        ok = math.isfinite(float(value))
    except OverflowError:  # an integer beyond the doubles
        raise StateRefused(f"{where} = {short(value, 40)} is not a number a double can hold") from None
    if finite and not ok:
        raise StateRefused(f"{where} = {short(value, 40)} is not finite")


def check_text(where: str, value: Any) -> None:
    """None or a text of at most _MAX_TEXT characters."""
    if value is not None and not (isinstance(value, str) and len(value) <= _MAX_TEXT):
        raise StateRefused(f"{where} = {short(value, 40)} is not a text of at most {_MAX_TEXT} characters (or null)")
