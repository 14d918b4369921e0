"""Shared fixtures: the repository's configs and the `omnitrack` program beside the bindings."""

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = REPO / "configs"


def program() -> pathlib.Path:
    """The `omnitrack` program: $OMNITRACK_BIN, else the workspace's release or debug build."""
    env = os.environ.get("OMNITRACK_BIN")
    candidates = [pathlib.Path(env)] if env else [REPO / "target/release/omnitrack", REPO / "target/debug/omnitrack"]
    for c in candidates:
        if c.is_file():
            return c
    found = shutil.which("omnitrack")
    if found:
        return pathlib.Path(found)
    raise RuntimeError("the omnitrack program is needed to compare with: cargo build -p omnitrack (or set OMNITRACK_BIN)")


@pytest.fixture
def run_program(tmp_path):
    def run(*args):
        return subprocess.run([str(program()), *map(str, args)], capture_output=True, text=True, cwd=tmp_path)

    return run


@pytest.fixture
def fig5():
    return CONFIGS / "scenarios/fig5.toml"
