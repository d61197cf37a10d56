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

    See :func:`orchestrator.slaves.leave_process`: the abort at shutdown with pythonfmu FMUs
    loaded would turn a green run into exit code 134.
    """
    if "status" in _EXIT and not hasattr(config, "workerinput"):
        from orchestrator.slaves import leave_process

        leave_process(_EXIT["status"])
