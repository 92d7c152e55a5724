"""flexsa from Python: SALib's ``sobol.analyze`` and ``sobol.sample``, computed by flexsa, and
flexsa's two-link flexible arm (one design, many designs in parallel, whole studies, stores).

A SALib user changes one import::

    import flexsa
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-3.14159, 3.14159]] * 3}
    X = flexsa.sample(problem, 1024)            # SALib's Saltelli rows, row for row
    Y = my_model(X)
    Si = flexsa.analyze(problem, Y, seed=1)     # SALib's keys and values, plus S1_ci, ...

Errors are :class:`StudyError` (bad input; also a ``ValueError``) or :class:`RunError` (a run
that failed; also a ``RuntimeError``), with the command line's messages.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from itertools import combinations

import numpy as np

from . import _flexsa

__all__ = [
    "FlexsaError",
    "StudyError",
    "RunError",
    "ResultDict",
    "analyze",
    "sample",
    "simulate",
    "simulate_many",
    "run",
    "load_store",
    "OUTPUTS",
    "JOINT_OUTPUTS",
]

__version__ = _flexsa.VERSION

#: The arm's outputs, in the order of :func:`simulate_many`'s columns (rigid joints).
#: Arms with elastic joints add :data:`JOINT_OUTPUTS` after them.
OUTPUTS, JOINT_OUTPUTS = (tuple(names) for names in _flexsa.output_names())


class FlexsaError(Exception):
    """An error of flexsa. ``exit_code`` is the code the command line exits with for it."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


class StudyError(FlexsaError, ValueError):
    """Bad input, found before any work: a problem dict, a study, an argument, a store of
    another study (the command line's exit code 2)."""


class RunError(FlexsaError, RuntimeError):
    """A run that failed: a simulation that failed in :func:`simulate`, a failed write, a store
    locked by another run (the command line's exit code 1)."""


def _call(function, *args, **kwargs):
    try:
        return function(*args, **kwargs)
    except _flexsa.Failure as failure:
        code, message = failure.args
        kind = StudyError if code == _flexsa.BAD_INPUT else RunError
        raise kind(message, code) from None


def _bad(message: str):
    return StudyError(message, _flexsa.BAD_INPUT)


def _problem(problem, need_bounds: bool):
    """The names and (for sampling) bounds of a SALib problem dict, checked."""
    if not isinstance(problem, dict):
        raise _bad(f"problem: expected a dict with keys num_vars, names, bounds, got {type(problem).__name__}")
    for key in ("num_vars", "names") + (("bounds",) if need_bounds else ()):
        if key not in problem:
            raise _bad(f"problem: missing key {key!r} (a SALib problem has num_vars, names and bounds)")
    if problem.get("groups") is not None:
        raise _bad("problem['groups']: groups of factors are not supported; give one name per factor")
    dists = problem.get("dists")
    if dists is not None and any(d != "unif" for d in dists):
        raise _bad(f"problem['dists'] = {dists!r}: only 'unif' (uniform over bounds) is supported")
    d = problem["num_vars"]
    if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
        raise _bad(f"problem['num_vars'] = {d!r}: must be a whole number of factors, at least 1")
    names = problem["names"]
    if isinstance(names, str) or len(names) != d or not all(isinstance(n, str) for n in names):
        raise _bad(f"problem['names'] = {names!r}: must be a list of {d} strings (num_vars = {d})")
    bounds = None
    if need_bounds:
        try:
            bounds = np.asarray(problem["bounds"], dtype=np.float64)
        except (TypeError, ValueError):
            raise _bad(f"problem['bounds'] = {problem['bounds']!r}: must be {d} pairs of numbers [min, max]") from None
        if bounds.shape != (d, 2):
            raise _bad(
                f"problem['bounds']: shape {bounds.shape}, must be ({d}, 2): one [min, max] per factor (num_vars = {d})"
            )
    return int(d), list(names), bounds


class ResultDict(dict):
    """SALib's ``ResultDict``: the indices by key, and :meth:`to_df` for pandas DataFrames."""

    def __init__(self, *args, problem=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.problem = problem

    def to_df(self):
        """``[total, first]`` (and ``second`` with second order) DataFrames, as SALib's
        ``ResultDict.to_df`` gives them."""
        import pandas as pd

        names = list(self.problem["names"])
        frames = [
            pd.DataFrame({"ST": self["ST"], "ST_conf": self["ST_conf"]}, index=names),
            pd.DataFrame({"S1": self["S1"], "S1_conf": self["S1_conf"]}, index=names),
        ]
        if "S2" in self:
            # SALib's index: the pairs, or with two factors the one pair of names as a list.
            pairs = list(combinations(names, 2)) if len(names) > 2 else (names,)
            at = [(names.index(i), names.index(j)) for i, j in pairs]
            frames.append(
                pd.DataFrame(
                    {"S2": [self["S2"][i, j] for i, j in at], "S2_conf": [self["S2_conf"][i, j] for i, j in at]},
                    index=pairs,
                )
            )
        return frames


def analyze(
    problem,
    Y,
    calc_second_order=True,
    num_resamples=1000,
    conf_level=0.95,
    print_to_console=False,
    seed=None,
    estimator="salib",
):
    """Sobol indices of ``Y`` (a model's outputs on :func:`sample`'s rows), as SALib's
    ``SALib.analyze.sobol.analyze`` computes them.

    Returns a :class:`ResultDict` with SALib's keys ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` and,
    with second order, ``S2``, ``S2_conf`` (D x D, NaN off the upper triangle). ``*_conf`` is
    SALib's ``z * sd`` of the bootstrap; flexsa adds the percentile intervals ``S1_ci``,
    ``ST_ci`` (D x 2) and ``S2_ci`` (D x D x 2), and ``failed``, ``used_base_rows``,
    ``warnings``.

    The bootstrap draws its rows as SALib does (``numpy.random.default_rng(seed)``), so with
    ``estimator="salib"`` and a seed every value equals SALib's (to rounding, 1e-12).
    ``estimator="azzini"`` (second order only) uses all four of A, B, AB_i and BA_i in every
    index: smaller errors at the same N. A base row with a NaN or infinite output is left out
    (at most 10 % may be) and counted in ``failed``, with a warning. Unlike SALib, the default
    ``num_resamples`` is 1000.
    """
    d, names, _ = _problem(problem, need_bounds=False)
    y = np.ascontiguousarray(Y, dtype=np.float64)
    if y.ndim != 1:
        raise _bad(f"Y: shape {y.shape}, must be 1-D (one output value per row of the sample)")
    step = 2 * d + 2 if calc_second_order else d + 2
    if y.size == 0 or y.size % step:
        raise _bad(
            f"Y: {y.size} values, not a positive multiple of {step} = "
            + ("2 num_vars + 2" if calc_second_order else "num_vars + 2")
            + f" (num_vars = {d}, calc_second_order = {calc_second_order}); "
            "check that calc_second_order matches the option used when sampling"
        )
    n = y.size // step
    if isinstance(num_resamples, bool) or not isinstance(num_resamples, (int, np.integer)) or num_resamples < 2:
        raise _bad(f"num_resamples = {num_resamples!r}: must be a whole number, at least 2 (1000 is usual)")
    used = int(np.isfinite(y.reshape(n, step)).all(axis=1).sum())
    # SALib's draws: resample b uses the rows r[:, b].
    drawn = np.random.default_rng(seed).integers(max(used, 1), size=(used, int(num_resamples)))
    raw = _call(
        _flexsa.sobol_indices,
        y,
        n,
        d,
        bool(calc_second_order),
        float(conf_level),
        estimator,
        names,
        np.ascontiguousarray(drawn, dtype=np.int64),
    )
    result = ResultDict(problem=problem)
    for key in ("S1", "ST"):
        result[key] = np.array(raw[key])
        result[key + "_conf"] = np.array(raw[key + "_conf"])
    for key in ("S1", "ST"):
        result[key + "_ci"] = np.column_stack([raw[key + "_low"], raw[key + "_high"]])
    if calc_second_order:
        square = lambda key: np.array(raw[key]).reshape(d, d)  # noqa: E731
        result["S2"] = square("S2")
        result["S2_conf"] = square("S2_conf")
        result["S2_ci"] = np.stack([square("S2_low"), square("S2_high")], axis=-1)
    result["failed"] = raw["failed"]
    result["used_base_rows"] = raw["used_base_rows"]
    result["warnings"] = raw["warnings"]
    if raw["failed"]:
        warnings.warn(
            f"{raw['failed']} of {n} base rows have a NaN or infinite output and were left out",
            RuntimeWarning,
            stacklevel=2,
        )
    if print_to_console:
        for frame in result.to_df():
            print(frame)
    return result


def sample(problem, N, calc_second_order=True, scramble=False, skip_values=0, seed=None):
    """Saltelli's design from the Sobol sequence (Joe-Kuo directions), in SALib's row order:
    ``N * (2 D + 2)`` rows with second order, ``N * (D + 2)`` without.

    Unscrambled, the rows equal SALib's ``SALib.sample.sobol.sample(problem, N,
    calc_second_order=..., scramble=False, skip_values=...)`` exactly. ``skip_values`` Sobol
    points are skipped first (SALib's default 0 keeps the all-zero first point; 1 is flexsa's
    study default). ``scramble=True`` applies flexsa's own random linear scramble and digital
    shift seeded by ``seed``: a valid scrambled design, not SALib's (SciPy's) rows.
    """
    d, names, bounds = _problem(problem, need_bounds=True)
    for key, value, least in (("N", N, 2), ("skip_values", skip_values, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
            raise _bad(f"{key} = {value!r}: must be a whole number, at least {least}")
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % 2**64) if scramble else 0
    elif isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise _bad(f"seed = {seed!r}: must be a whole number from 0 to 2^64 - 1, or None")
    raw, rows, notes = _call(
        _flexsa.saltelli_design,
        names,
        [tuple(b) for b in bounds.tolist()],
        int(N),
        bool(calc_second_order),
        bool(scramble),
        int(skip_values),
        int(seed),
    )
    if skip_values > 1 and N & (N - 1):
        notes = notes + [f"N = {N} is not a power of two, so the Sobol points lose their balance properties"]
    for note in notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    return np.frombuffer(raw, dtype="<f8").reshape(rows, d).copy()


def _study_text(study) -> str:
    """A study given as a dict, or a path to its JSON file, as JSON text."""
    if isinstance(study, dict):
        return json.dumps(study)
    if isinstance(study, (str, os.PathLike)):
        try:
            with open(study, encoding="utf-8") as f:
                return f.read()
        except OSError as e:
            raise _bad(f"study: cannot read study file {os.fspath(study)}: {e.strerror}") from None
    raise _bad(f"study: expected a dict or the path of a study file, got {type(study).__name__}")


def _setting(name, value) -> tuple:
    if isinstance(value, bool):
        return name, "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return name, str(int(value))
    if isinstance(value, (float, np.floating)):
        return name, repr(float(value))
    if isinstance(value, str):
        return name, value
    raise _bad(f"{name} = {value!r}: give a number (SI), or text as --set takes it (e.g. '80cm')")


def simulate(study=None, **fields):
    """One arm design, as ``flexsa simulate --study STUDY --set NAME=VALUE ...`` prints it: a
    dict of the outputs (``ve``, ``md``, ...), ``stats`` and ``params``.

    ``study`` (a dict or a study file's path) gives the model settings, default the embedded
    korayem2013 study; each keyword sets a field, a number in SI or text with a unit
    (``L1="80cm"``). A simulation that fails raises :class:`RunError`.
    """
    text = None if study is None else _study_text(study)
    sets = [_setting(name, value) for name, value in fields.items()]
    return json.loads(_call(_flexsa.simulate_json, text, sets))


def simulate_many(rows, fields, study=None, threads=None):
    """Many arm designs in parallel (the GIL released): row ``i`` of ``rows`` (designs x
    fields, SI) sets ``fields`` on the study's settings. Returns the designs x outputs array,
    columns :data:`OUTPUTS` (then :data:`JOINT_OUTPUTS` for elastic joints).

    Every row is checked before any simulation (a bad value raises :class:`StudyError` naming
    the row and the field); a design whose simulation fails gets NaN outputs, with a warning.
    ``threads`` defaults to every core.
    """
    names = [fields] if isinstance(fields, str) else list(fields)
    x = np.ascontiguousarray(rows, dtype=np.float64)
    if x.ndim == 1 and len(names) == 1:
        x = x.reshape(-1, 1)
    if x.ndim != 2 or x.shape[1] != len(names):
        raise _bad(f"rows: shape {x.shape}, but {len(names)} fields are named: give a (designs, {len(names)}) array")
    text = None if study is None else _study_text(study)
    raw, columns, failed = _call(_flexsa.simulate_rows, text, names, x, _threads(threads))
    if failed:
        row, error = failed[0]
        warnings.warn(
            f"{len(failed)} of {len(x)} designs failed and have NaN outputs; the first, row {row}: {error}",
            RuntimeWarning,
            stacklevel=2,
        )
    return np.frombuffer(raw, dtype="<f8").reshape(len(x), len(columns)).copy()


def _threads(threads):
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise _bad(f"threads = {threads!r}: must be a whole number, at least 1, or None for every core")
    return int(threads)


def run(study, store=None, threads=None, fresh=False):
    """A study (a dict or a study file's path) run as ``flexsa run`` runs it; returns its
    report as a dict (the JSON report's content).

    ``store`` (a path) keeps every finished evaluation, so that a later call resumes; without
    it nothing is written. Ctrl-C stops the run after the simulations in progress and raises
    ``KeyboardInterrupt``, with everything finished in the store.
    """
    text = _study_text(study)
    path = None if store is None else os.fspath(store)
    return json.loads(_call(_flexsa.run_study, text, path, bool(fresh), _threads(threads)))


def load_store(path):
    """A store's evaluations as a pandas DataFrame, the columns of ``flexsa export``."""
    import pandas as pd

    return pd.read_csv(io.StringIO(_call(_flexsa.export_store, os.fspath(path))))
