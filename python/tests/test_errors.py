"""Bad input raises a Python exception naming what is wrong, never crashes the interpreter;
bad input is a flexsa.StudyError, also a ValueError, with the command line's exit class."""

import numpy as np
import pytest

import flexsa
from conftest import ISHIGAMI, ROOT


def fails(match, function, *args, **kwargs):
    with pytest.raises(flexsa.StudyError, match=match) as caught:
        function(*args, **kwargs)
    assert isinstance(caught.value, ValueError) and caught.value.exit_code == 2
    return caught.value


def test_problem_dicts_are_checked():
    y = np.zeros(8 * 16)
    fails("missing key 'names'", flexsa.analyze, {"num_vars": 3, "bounds": ISHIGAMI["bounds"]}, y)
    fails("missing key 'bounds'", flexsa.sample, {"num_vars": 3, "names": ["a", "b", "c"]}, 16)
    fails(r"bounds'\]: shape \(3, 3\)", flexsa.sample, {**ISHIGAMI, "bounds": [[0, 1, 2]] * 3}, 16)
    fails(r"bounds'\]: shape \(2, 2\)", flexsa.sample, {**ISHIGAMI, "bounds": [[0, 1]] * 2}, 16)
    fails(r"names'\] = \['a'\]", flexsa.analyze, {**ISHIGAMI, "names": ["a"]}, y)
    fails("groups", flexsa.sample, {**ISHIGAMI, "groups": ["g", "g", "h"]}, 16)
    fails("only 'unif'", flexsa.sample, {**ISHIGAMI, "dists": ["norm", "unif", "unif"]}, 16)
    fails("expected a dict", flexsa.analyze, [1, 2, 3], y)


def test_outputs_and_options_are_checked():
    fails("Y: 100 values, not a positive multiple of 8", flexsa.analyze, ISHIGAMI, np.zeros(100))
    fails(r"Y: shape \(16, 8\)", flexsa.analyze, ISHIGAMI, np.zeros((16, 8)))
    fails("num_resamples = 1", flexsa.analyze, ISHIGAMI, np.random.default_rng(0).random(128), num_resamples=1)
    fails("confidence", flexsa.analyze, ISHIGAMI, np.random.default_rng(0).random(128), conf_level=1.5)
    fails("estimator", flexsa.analyze, ISHIGAMI, np.random.default_rng(0).random(128), estimator="sobol")
    fails("constant", flexsa.analyze, ISHIGAMI, np.ones(128))
    fails("N = 0", flexsa.sample, ISHIGAMI, 0)


def test_arm_inputs_are_checked_before_any_simulation():
    fails("T1", flexsa.simulate, T1=-0.002)
    fails("no_such_field", flexsa.simulate, no_such_field=1.0)
    fails("row 1: .*T1", flexsa.simulate_many, np.array([[0.002], [-1.0]]), ["T1"])
    fails(r"rows: shape \(2, 2\)", flexsa.simulate_many, np.zeros((2, 2)), ["T1"])
    fails("threads = 0", flexsa.simulate_many, np.array([[0.002]]), ["T1"], threads=0)


def test_studies_and_stores_are_checked(tmp_path):
    fails("cannot read study file", flexsa.run, tmp_path / "missing.json")
    fails("name", flexsa.run, {"model": {"type": "ishigami"}})
    fails("not the arm", flexsa.simulate, study=ROOT / "studies" / "ishigami.json")
    missing = tmp_path / "missing.sqlite"
    with pytest.raises(flexsa.FlexsaError):
        flexsa.load_store(missing)
    assert not missing.exists()
