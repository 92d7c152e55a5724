"""The README's Python example, run as written: it must work on a fresh install, and its
comments' claims hold (SALib's rows; the arm's outputs by name; SALib's frames)."""

import re

import numpy as np
from SALib.sample import sobol as salib_sample

import flexsa
from conftest import ROOT


def test_the_readme_example_runs_as_written():
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(blocks) == 1, "the README has one Python example"
    scope = {}
    exec(compile(blocks[0], "README.md", "exec"), scope)
    problem, X, Y, Si = scope["problem"], scope["X"], scope["Y"], scope["Si"]
    assert np.array_equal(X, salib_sample.sample(problem, 256, scramble=False, skip_values=1))
    assert Y.shape == (len(X), len(flexsa.OUTPUTS))
    assert np.all(np.isfinite(Y))
    total, first, second = scope["total"], scope["first"], scope["second"]
    assert list(first.columns) == ["S1", "S1_conf"] and list(first.index) == problem["names"]
    assert np.array_equal(first["S1"].to_numpy(), Si["S1"])
