"""Collected only by tests/test_ci_skips.py: one test that skips for a missing package, one for an allowed reason."""

import pytest


def test_needs_a_package_that_is_not_installed():
    pytest.importorskip("quadcosim_no_such_package")


def test_needs_a_git_checkout():
    pytest.skip("not a git checkout")
