"""Shared fixtures: seeded rng, the shared data folder, a CLI runner."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
REAL = SHARED / "data" / "real"
PHYSICS_REFERENCE = SHARED / "physics" / "REFERENCE.md"


@pytest.fixture
def rng():
    """A seeded random generator (tests are reproducible)."""
    return np.random.default_rng(12345)


@pytest.fixture
def real_data():
    """Folder of real recordings in ../shared/data/real; skips when absent."""
    if not REAL.is_dir():
        pytest.skip("../shared/data/real is absent")
    return REAL


class CLIResult:
    def __init__(self, code: int, out: str, err: str):
        self.exit_code = code
        self.stdout = out
        self.stderr = err

    def json(self):
        import json

        return json.loads(self.stdout)


@pytest.fixture
def cli(capsys):
    """Run the CLI in-process: ``cli("engine", "--json")`` -> CLIResult(exit_code, stdout, stderr)."""
    from rattlediag.cli import main

    def run(*args: str) -> CLIResult:
        capsys.readouterr()
        code = main([str(a) for a in args])
        cap = capsys.readouterr()
        return CLIResult(code, cap.out, cap.err)

    return run
