"""Shared fixtures of the `dexlfd` package tests. They run under `make test` through
python/dexlfd-py/tests/python_package.rs, which stages the package with the freshly built
extension module and sets DEXLFD_BIN (the CLI of the same build) and DEXLFD_SHARED_DATA."""

import os
import subprocess
from pathlib import Path

import pytest


def _env_path(name: str) -> Path:
    value = os.environ.get(name)
    if not value:
        pytest.skip(f"{name} is not set (run through `make test`)")
    return Path(value)


@pytest.fixture(scope="session")
def dexlfd_cli():
    """Runs the dexlfd CLI of the same build; returns the CompletedProcess."""
    exe = _env_path("DEXLFD_BIN")

    def run(*args, check=True, cwd=None):
        p = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, cwd=cwd)
        if check and p.returncode != 0:
            raise AssertionError(f"dexlfd {' '.join(map(str, args))} failed:\n{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def shared_data() -> Path:
    return _env_path("DEXLFD_SHARED_DATA")
