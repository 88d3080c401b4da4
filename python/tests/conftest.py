"""Shared fixtures: the command line (MSKSTAB_CLI) and a runner that returns its files."""
import json
import os
import pathlib
import subprocess

import pytest

import mskstab  # noqa: F401  (fails early when PYTHONPATH does not hold the built module)


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("MSKSTAB_CLI")
    if not path:
        pytest.skip("MSKSTAB_CLI (the built mskstab command) is not set")
    return path


def run_cli(cli, *args, check=True):
    r = subprocess.run([cli, *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"{args} failed ({r.returncode}): {r.stderr}")
    return r


def read_json(path):
    return json.loads(pathlib.Path(path).read_text())
