"""Shared fixtures: the repository's root, the command line built beside the package (the
peer that the package's results must equal), and SALib's test problems."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """Runs the `flexsa` command line (FLEXSA_BIN, default target/release/flexsa)."""
    binary = Path(os.environ.get("FLEXSA_BIN", ROOT / "target" / "release" / "flexsa"))
    assert binary.is_file(), f"{binary} is missing: build it with cargo build --release"

    def run(*args, cwd=None):
        done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True, cwd=cwd)
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run


@pytest.fixture(scope="session")
def root():
    return ROOT


def study(name):
    return json.loads((ROOT / "studies" / f"{name}.json").read_text())


ISHIGAMI = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
# Sobol's G function with a = 0, 1, 4.5, 9, 99, 99, 99, 99 (Saltelli et al. 2010's case).
G_A = np.array([0, 1, 4.5, 9, 99, 99, 99, 99])
G = {"num_vars": 8, "names": [f"x{i + 1}" for i in range(8)], "bounds": [[0.0, 1.0]] * 8}


def ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def g_function(x):
    return np.prod((np.abs(4 * x - 2) + G_A) / (1 + G_A), axis=1)
