"""Fixtures shared by the test files."""

import os

import pytest


@pytest.fixture(scope="module")
def fwsim() -> str:
    """The firmware_sim executable tests/run.sh built (IPILC_FIRMWARE_SIM); under CI it must exist."""
    path = os.environ.get("IPILC_FIRMWARE_SIM", "")
    if not (path and os.access(path, os.X_OK)):
        msg = f"firmware_sim not found: IPILC_FIRMWARE_SIM={path!r} (tests/run.sh builds it and sets it)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return path
