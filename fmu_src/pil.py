"""Processor in the loop: a controller's test firmware (native/target/qc_fw_main.c) under QEMU, driven lock-step over
its channel, as the core of a PIL controller FMU (the slave written by quadcosim/fmus/embedded/pil.py) and of the
embedded build's checks (quadcosim/fmus/embedded). Every failure (no emulator, a crash, a stall) is a PilError naming
it, within the timeout: never a hang. The standard library and the bundled cores only: the FMU bundles this file."""

from __future__ import annotations

import json
import os
import select
import shutil
import struct
import subprocess
import tempfile
import time
from dataclasses import dataclass, fields
from pathlib import Path

from fmu_src.control.estimator import ControllerError
from fmu_src.control.paramspec import from_flat

HELLO = struct.Struct("<6I")
MAGIC, PROTOCOL = 0x57464351, 1
N_IN, N_OUT = 18, 12  # the test firmware's (native/target/qc_fw_main.c): its inputs, the least of its outputs


class PilError(RuntimeError):
    """The firmware under emulation failed: not started, crashed or stalled (named in the message)."""


@dataclass
class Reply:
    status: int
    text: str
    outputs: tuple[float, ...]


@dataclass(frozen=True)
class EmulatorSpec:
    """How a target's firmware runs: the emulator's command before the firmware (`kernel_flag` then its path, or the
    path alone in user mode), and the channel (named pipes qc_in / qc_out over semihosting, or stdin / stdout)."""

    name: str
    emulator: tuple[str, ...]
    kernel_flag: str
    fifo_channel: bool
    install_hint: str


class Emulator:
    """One test firmware running under its emulator; `timeout` seconds bound every exchange (start-up included).
    `sizes`: the (inputs, outputs) its hello must announce, or None to take the firmware's own (a flight API's:
    examples/firmware/main.c); `n_in` and `n_out` are those of every step."""

    def __init__(
        self,
        elf: Path,
        tgt: EmulatorSpec,
        timeout: float = 10.0,
        plugin: list[str] | None = None,
        sizes: tuple[int, int] | None = (N_IN, N_OUT),
    ) -> None:
        self.tgt, self.timeout, self.elf = tgt, timeout, Path(elf)
        self.proc = None
        if shutil.which(tgt.emulator[0]) is None:
            raise PilError(f"{tgt.name}: the emulator {tgt.emulator[0]} is not installed ({tgt.install_hint})")
        if not self.elf.is_file():
            raise PilError(f"{tgt.name}: no firmware at {self.elf}")
        self._dir = tempfile.TemporaryDirectory(prefix="qc_fw_")
        cwd = Path(self._dir.name)
        argv = [*tgt.emulator, *(["-plugin", ",".join(plugin)] if plugin else [])]
        if tgt.kernel_flag:
            argv += [tgt.kernel_flag, str(self.elf.resolve())]
        else:  # user mode runs the program itself, which must be executable (an unzipped FMU's files are not)
            program = cwd / self.elf.name
            shutil.copyfile(self.elf, program)
            program.chmod(0o755)
            argv.append(str(program))
        self._rd = self._wr = -1
        if tgt.fifo_channel:
            os.mkfifo(cwd / "qc_in")
            os.mkfifo(cwd / "qc_out")
            # our read end first and non-blocking, so that the firmware's open of qc_out never waits for us
            self._rd = os.open(cwd / "qc_out", os.O_RDONLY | os.O_NONBLOCK)
            self.proc = subprocess.Popen(
                argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
            )
            self._wr = self._open_writer(cwd / "qc_in")
        else:
            self.proc = subprocess.Popen(argv, cwd=cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            self._rd, self._wr = self.proc.stdout.fileno(), self.proc.stdin.fileno()
            os.set_blocking(self._rd, False)
        self._connected = not tgt.fifo_channel
        magic, protocol, self.n_params, self.n_in, self.n_out, self.messages = HELLO.unpack(self._read(HELLO.size, "start-up"))
        if (magic, protocol, *(sizes or (self.n_in, self.n_out))) != (MAGIC, PROTOCOL, self.n_in, self.n_out):
            raise PilError(f"{self.elf.name} on {tgt.name}: not a test firmware of protocol {PROTOCOL} (hello {magic:#x})")

    def _open_writer(self, path: Path) -> int:
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
                os.set_blocking(fd, True)
                return fd
            except OSError:
                self._check_alive("start-up")
                if time.monotonic() > deadline:
                    self.close()
                    raise PilError(
                        f"{self.elf.name} on {self.tgt.name}: the emulator did not open its channel within {self.timeout} s"
                    ) from None
                time.sleep(0.002)

    def _check_alive(self, what: str) -> None:
        code = self.proc.poll()
        if code is not None:
            err = self.proc.stderr.read().decode(errors="replace").strip() if self.proc.stderr else ""
            self.close()
            reason = "a fault (status 99)" if code == 99 else f"status {code}"
            raise PilError(
                f"{self.elf.name} on {self.tgt.name}: the emulator ended during {what} with {reason}"
                + (f": {err}" if err else "")
            )

    def _read(self, n: int, what: str) -> bytes:
        buf = bytearray()
        deadline = time.monotonic() + self.timeout
        while len(buf) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                self.close()
                raise PilError(f"{self.elf.name} on {self.tgt.name}: no answer within {self.timeout} s during {what} (stalled)")
            ready, _, _ = select.select([self._rd], [], [], min(left, 0.2))
            if not ready:
                self._check_alive(what)
                continue
            try:
                chunk = os.read(self._rd, n - len(buf))
            except BlockingIOError:
                continue
            if not chunk:  # end of file: the firmware has not opened its end yet, or it is gone
                if self._connected:  # gone: give the emulator a moment to exit, so that its status is reported
                    try:
                        self.proc.wait(timeout=1.0)
                    except subprocess.TimeoutExpired:
                        pass
                self._check_alive(what)
                if self._connected:
                    self.close()
                    raise PilError(f"{self.elf.name} on {self.tgt.name}: the channel closed during {what}")
                time.sleep(0.001)
                continue
            self._connected = True
            buf += chunk
        return bytes(buf)

    def _send(self, data: bytes, what: str) -> None:
        try:
            os.write(self._wr, data)
        except OSError as exc:
            self._check_alive(what)
            raise PilError(f"{self.elf.name} on {self.tgt.name}: cannot send {what}: {exc}") from None

    def _reply(self, what: str) -> Reply:
        status, length = struct.unpack("<iI", self._read(8, what))
        text = self._read(length, what).decode(errors="replace") if length else ""
        return Reply(status, text, struct.unpack(f"<{self.n_out}d", self._read(8 * self.n_out, what)))

    def defaults(self) -> tuple[float, ...]:
        self._send(b"D", "defaults")
        return struct.unpack(f"<{self.n_params}d", self._read(8 * self.n_params, "defaults"))

    def _params(self, params: list[float]) -> bytes:
        if len(params) != self.n_params:
            raise PilError(f"{self.elf.name}: {len(params)} parameters given, the firmware takes {self.n_params}")
        return struct.pack(f"<{self.n_params}d", *params)

    def init(self, params: list[float]) -> Reply:
        self._send(b"I" + self._params(params), "init")
        return self._reply("init")

    def retune(self, params: list[float], applied: tuple[float, float, float]) -> Reply:
        self._send(b"R" + self._params(params) + struct.pack("<3d", *applied), "retune")
        return self._reply("retune")

    def step(self, t: float, h: float, inputs: list[float]) -> Reply:
        self._send(b"S" + struct.pack(f"<{2 + self.n_in}d", t, h, *inputs), f"the step at t = {t!r} s")
        return self._reply(f"the step at t = {t!r} s")

    def memory(self) -> tuple[int, int, int]:
        """(sizeof the controller, sizeof its params, bytes of stack used so far; 0 where not measured)."""
        self._send(b"M", "memory")
        return struct.unpack("<3I", self._read(12, "memory"))

    def close(self) -> int | None:
        """Ask the firmware to quit, then end the emulator (killed when it does not exit within a second)."""
        if self.proc is None:
            return None
        if self.proc.poll() is None and self._wr >= 0:
            try:
                os.write(self._wr, b"Q")
            except OSError:
                pass
        try:
            code = self.proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        if self.tgt.fifo_channel:
            for fd in (self._rd, self._wr):
                if fd >= 0:
                    os.close(fd)
        else:
            for stream in (self.proc.stdin, self.proc.stdout):
                try:
                    stream.close()
                except OSError:
                    pass
        if self.proc.stderr:
            self.proc.stderr.close()
        self._rd = self._wr = -1
        self.proc = None
        self._dir.cleanup()
        return code

    def __enter__(self) -> Emulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def param_vector(groups: tuple[type, ...], values: dict[str, float]) -> list[float]:
    """Flat FMU parameter values in the order of the C params struct (qc_ctrl_<key>_params): the groups in registry
    order, their fields in declaration order, arrays element by element (missing values: the defaults)."""
    out: list[float] = []
    for group in groups:
        g = from_flat(group, values)
        for f in fields(group):
            value = getattr(g, f.name)
            out += [float(x) for x in value] if isinstance(value, tuple) else [float(value)]
    return out


class PilController:
    """The controller core of a PIL FMU: the same attributes and calls as BacksteppingController, computed by the
    firmware under QEMU. resources/pil.json names the firmware and the emulator's command line."""

    def __init__(self, resources: Path, groups: tuple[type, ...], values: dict[str, float]) -> None:
        spec = json.loads((Path(resources) / "pil.json").read_text())
        self.groups = groups
        tgt = EmulatorSpec(
            spec["target"], tuple(spec["emulator"]), spec["kernel_flag"], spec["fifo_channel"], spec["install_hint"]
        )
        # the firmware's own output count: the 12 standard, then its law's own (the cascade's, INDI's, the geometric's)
        self.emulator = Emulator(Path(resources) / spec["firmware"], tgt, timeout=float(spec["timeout_s"]), sizes=None)
        if self.emulator.n_in != N_IN or self.emulator.n_out < N_OUT:
            self.emulator.close()
            raise PilError(
                f"{spec['firmware']}: announces {self.emulator.n_in} inputs and {self.emulator.n_out} outputs; a test "
                f"firmware has {N_IN} and at least {N_OUT}"
            )
        self._take(self.emulator.init(param_vector(groups, values)), ValueError)

    def _take(self, reply: Reply, error: type[Exception]) -> None:
        if reply.status != 0:
            raise error(reply.text or f"the firmware refused the call (status {reply.status})")
        y = reply.outputs
        self.tau, self.e_theta, self.theta_used, self.lumped_hat = y[0:3], y[3:6], y[6:9], y[9:12]
        self.diagnostics = y[N_OUT:]  # the law's own outputs (none for backstepping)

    def step(self, t: float, h: float, theta, omega, ref, dref, ddref, applied=None) -> tuple[float, float, float]:
        # a law without the applied torque (the cascade, the geometric law) takes none: its slots carry zeros
        u = [*theta, *omega, *ref, *dref, *ddref, *(applied if applied is not None and len(applied) else (0.0, 0.0, 0.0))]
        self._take(self.emulator.step(t, h, u), ControllerError)
        return self.tau

    def retune(self, values: dict[str, float], applied) -> None:
        applied = tuple(applied) if len(applied) else (0.0, 0.0, 0.0)  # as in step: a law without it takes zeros
        self._take(self.emulator.retune(param_vector(self.groups, values), applied), ValueError)

    def get_state(self) -> dict:
        raise PilError("the state of a processor-in-the-loop controller lives in the emulated target: no FMU state")

    def close(self) -> None:
        self.emulator.close()

    def __del__(self) -> None:
        emulator = getattr(self, "emulator", None)
        if emulator is not None:
            emulator.close()
