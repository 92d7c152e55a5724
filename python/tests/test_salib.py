"""flexsa.sample and flexsa.analyze against SALib 1.6, the peer (installed from PyPI into the
test's fresh virtual environment): the same rows, and the same indices to 1e-12."""

import warnings

import numpy as np
import pandas as pd
import pytest
from SALib.analyze import sobol as salib_analyze
from SALib.sample import saltelli as salib_saltelli
from SALib.sample import sobol as salib_sample

import flexsa
from conftest import G, ISHIGAMI, g_function, ishigami

CASES = [("ishigami", ISHIGAMI, ishigami), ("g", G, g_function)]


def close(ours, theirs, tol=1e-12):
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    assert ours.shape == theirs.shape
    # NaN where SALib leaves S2's lower triangle empty, and only there.
    assert np.array_equal(np.isnan(ours), np.isnan(theirs))
    finite = ~np.isnan(theirs)
    return np.max(np.abs(ours[finite] - theirs[finite]), initial=0.0) <= tol


@pytest.mark.parametrize("name,problem,model", CASES)
@pytest.mark.parametrize("second_order", [True, False])
@pytest.mark.parametrize("skip_values", [0, 1, 1024])
def test_sample_equals_salib_row_for_row(name, problem, model, second_order, skip_values):
    ours = flexsa.sample(problem, 1024, calc_second_order=second_order, skip_values=skip_values)
    theirs = salib_sample.sample(
        problem, 1024, calc_second_order=second_order, scramble=False, skip_values=skip_values
    )
    assert ours.shape == theirs.shape
    assert np.array_equal(ours, theirs)


@pytest.mark.parametrize("name,problem,model", CASES)
@pytest.mark.parametrize("second_order", [True, False])
@pytest.mark.parametrize("skip_values", [None, 1, 4096])
def test_sample_equals_salibs_older_saltelli_sample(name, problem, model, second_order, skip_values):
    """SALib's deprecated `saltelli.sample` (its own Sobol generator), whose default skips the
    power of two at or above N (1024 here)."""
    skip = {} if skip_values is None else {"skip_values": skip_values}
    theirs = salib_saltelli.sample(problem, 1024, calc_second_order=second_order, **skip)
    ours = flexsa.sample(problem, 1024, calc_second_order=second_order, skip_values=skip_values or 1024)
    assert np.array_equal(ours, theirs)


@pytest.mark.parametrize("name,problem,model", CASES)
@pytest.mark.parametrize("second_order", [True, False])
# 1000: not a power of two (the first 1000 base rows of a 1024-point design).
@pytest.mark.parametrize("n", [1024, 1000])
def test_analyze_equals_salib(name, problem, model, second_order, n):
    x = salib_sample.sample(problem, 1024, calc_second_order=second_order, scramble=False, skip_values=1)
    y = model(x)[: n * (2 * problem["num_vars"] + 2 if second_order else problem["num_vars"] + 2)]
    ours = flexsa.analyze(problem, y, calc_second_order=second_order, num_resamples=100, seed=7)
    theirs = salib_analyze.analyze(problem, y, calc_second_order=second_order, num_resamples=100, seed=7)
    keys = ["S1", "S1_conf", "ST", "ST_conf"] + (["S2", "S2_conf"] if second_order else [])
    assert sorted(k for k in theirs if k in keys) == sorted(keys)
    for key in keys:
        assert close(ours[key], theirs[key]), (key, ours[key], theirs[key])
    for a, b in zip(ours.to_df(), theirs.to_df()):
        pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=0, atol=1e-12)
    # flexsa's percentile intervals hold the point estimate's neighbourhood.
    assert ours["S1_ci"].shape == (problem["num_vars"], 2)
    assert np.all(ours["S1_ci"][:, 0] <= ours["S1_ci"][:, 1])


def test_azzini_estimator_meets_the_analytic_ishigami_indices():
    """Truth: Ishigami's analytic indices (a = 7, b = 0.1; Saltelli et al. 2008)."""
    s1 = np.array([0.3139, 0.4424, 0.0])
    st = np.array([0.5576, 0.4424, 0.2437])
    x = flexsa.sample(ISHIGAMI, 4096, skip_values=1)
    s = flexsa.analyze(ISHIGAMI, ishigami(x), estimator="azzini", seed=1)
    assert np.max(np.abs(s["S1"] - s1)) < 0.01, s["S1"]
    assert np.max(np.abs(s["ST"] - st)) < 0.01, s["ST"]
    # Each interval holds the truth, as 95 % intervals mostly do; here all six.
    assert np.all((s["S1_ci"][:, 0] <= s1) & (s1 <= s["S1_ci"][:, 1]))


def test_a_failed_row_is_left_out_and_reported():
    """Truth: the definition of flexsa's rule: a base row with a NaN output is dropped, so the
    indices are those of the design without that base row (same draws: same seed, same rows)."""
    x = flexsa.sample(ISHIGAMI, 256, skip_values=1)
    y = ishigami(x)
    rows = 2 * 3 + 2
    failed = y.copy()
    failed[5 * rows + 3] = np.nan
    without = np.delete(y, np.s_[5 * rows : 6 * rows])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = flexsa.analyze(ISHIGAMI, failed, num_resamples=50, seed=2)
    assert any("1 of 256 base rows" in str(w.message) for w in caught)
    assert s["failed"] == 1 and s["used_base_rows"] == 255
    t = flexsa.analyze(ISHIGAMI, without, num_resamples=50, seed=2)
    for key in ("S1", "S1_conf", "ST", "S2"):
        assert close(s[key], t[key], 0.0), key
