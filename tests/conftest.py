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
