"""The host side of the test firmware (native/target/qc_fw_main.c) for the embedded build's checks: the emulator of a
target started through fmu_src/pil.py (which the PIL FMUs bundle), with the target's command line."""

from __future__ import annotations

import struct
from pathlib import Path

from fmu_src.pil import Emulator, EmulatorSpec, PilError, Reply

from .targets import Target

TargetError = PilError

__all__ = ["FirmwareProcess", "Reply", "TargetError", "spec_of"]


def spec_of(tgt: Target) -> EmulatorSpec:
    """How `tgt`'s firmware runs under its emulator."""
    return EmulatorSpec(tgt.name, tgt.emulator, tgt.kernel_flag, tgt.fifo_channel, tgt.install_hint())


class FirmwareProcess(Emulator):
    """A test firmware of `tgt` under its emulator (fmu_src.pil.Emulator), or a firmware of the flight API
    (examples/firmware/main.c): the sizes of its steps are those its hello announces (n_in, n_out)."""

    def __init__(self, elf: Path, tgt: Target, timeout: float = 10.0, plugin: list[str] | None = None) -> None:
        super().__init__(elf, spec_of(tgt), timeout, plugin, sizes=None)

    def configure(self, params: list[float], applied: tuple[float, float, float]) -> Reply:
        """The flight API's configure (examples/firmware/main.c): new parameters with the torque applied over the last
        step."""
        return self.retune(params, applied)

    def validate(self, params: list[float]) -> Reply:
        """The flight API's validate (examples/firmware/main.c): the parameters checked, nothing changed."""
        self._send(b"V" + self._params(params), "validate")
        return self._reply("validate")

    def reset(self) -> Reply:
        """The flight API's reset (examples/firmware/main.c): start again with the parameters in use."""
        self._send(b"Z", "reset")
        return self._reply("reset")

    def run(self, items: list[tuple[float, float, list[float]]], chunk: int = 128) -> list[Reply]:
        """The steps of `items` as runs of `chunk` ('B' of examples/firmware/main.c: one read and one write on the
        target per run, no round trip per step); the replies in order."""
        out: list[Reply] = []
        for start in range(0, len(items), chunk):
            part = items[start : start + chunk]
            data = b"".join(struct.pack(f"<{2 + self.n_in}d", t, h, *u) for t, h, u in part)
            self._send(b"B" + struct.pack("<I", len(part)) + data, "a run of steps")
            size = 8 + 8 * self.n_out
            data = self._read(size * len(part), f"the run from t = {part[0][0]!r} s")
            for i in range(len(part)):
                status, _ = struct.unpack_from("<ii", data, i * size)
                out.append(Reply(status, "", struct.unpack_from(f"<{self.n_out}d", data, i * size + 8)))
        return out
