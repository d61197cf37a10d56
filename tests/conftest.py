"""Shared fixtures: every FMU is built once per session (skipped when already up to date)."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SSP_DIR = REPO / "ssp"


@pytest.fixture(scope="session")
def fmu_paths():
    """``{model name: path of the built .fmu}`` for every FMU of ``fmus/``."""
    from fmus.build import build_all

    return build_all()


@pytest.fixture(scope="session")
def fmu_dir(fmu_paths):
    """The folder holding the built FMUs."""
    return next(iter(fmu_paths.values())).parent


_EXIT = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT["status"] = int(exitstatus)


def pytest_unconfigure(config):
    """Leave without interpreter finalization once pytest has reported everything.

    With pythonfmu FMUs loaded, the process now and then aborts during interpreter shutdown
    (a race in the FMU runtime's teardown, "corrupted double-linked list", seen here), which
    would turn a green run into exit code 134. The report is printed and flushed by now.
    """
    import os
    import sys

    if "status" in _EXIT and not hasattr(config, "workerinput"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT["status"])
