"""The command line's start: the commands' imports run with the cyclic collector paused, and only the process of one
command (main() without arguments) freezes what they built; a caller of main(argv) gets its collector back as it was."""

from __future__ import annotations

import gc
import sys

import pytest

from quadcosim.cli import main


@pytest.mark.parametrize("enabled", [True, False])
def test_main_with_arguments_leaves_the_collector_as_it_was(enabled: bool, capsys) -> None:
    """main(["--version"]) from a caller: the collector enabled or disabled as before, nothing frozen."""
    before = gc.isenabled()
    frozen = gc.get_freeze_count()
    (gc.enable if enabled else gc.disable)()
    try:
        with pytest.raises(SystemExit):
            main(["--version"])
        assert gc.isenabled() is enabled
        assert gc.get_freeze_count() == frozen
    finally:
        (gc.enable if before else gc.disable)()
    assert capsys.readouterr().out.startswith("quadcosim ")


def test_the_command_process_freezes_what_the_imports_built(monkeypatch, capsys) -> None:
    """main() as the console script calls it: after the commands' imports every live object is frozen (out of the
    collector's walks) and the collector is on again."""
    monkeypatch.setattr(sys, "argv", ["quadcosim", "--version"])
    try:
        with pytest.raises(SystemExit):
            main()
        assert gc.get_freeze_count() > 0 and gc.isenabled()
    finally:
        gc.unfreeze()
    assert capsys.readouterr().out.startswith("quadcosim ")
