"""The arm from Python against the command line (the same library, its printed results the
truth for the package): simulate, simulate_many, run, load_store; and Ctrl-C in a run."""

import io
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import flexsa
from conftest import ROOT, study


def test_simulate_equals_the_command_line(cli):
    ours = flexsa.simulate(L1=0.5, T2="3mm", modes=3)
    theirs = json.loads(cli("simulate", "--set", "L1=0.5", "--set", "T2=3mm", "--set", "modes=3"))
    assert ours == theirs


def test_simulate_with_a_study_equals_the_command_line(cli):
    path = ROOT / "studies" / "korayem2013-pd.json"
    ours = flexsa.simulate(study=path, W1=0.06)
    theirs = json.loads(cli("simulate", "--study", path, "--set", "W1=0.06"))
    assert ours == theirs
    # A dict gives the same settings as its file.
    assert flexsa.simulate(study=study("korayem2013-pd"), W1=0.06) == theirs


def test_simulate_applies_a_study_s_derived_fields_as_the_command_line_does(cli):
    # fixed-reach derives L1 = L1_share * 1.0 m and L2 = 1.0 m - L1.
    path = ROOT / "studies" / "fixed-reach.json"
    ours = flexsa.simulate(study=path, L1_share=0.6, T1="3mm", duration="0.5s", settle="0.1s")
    theirs = json.loads(cli("simulate", "--study", path, "--set", "L1_share=0.6", "--set", "T1=3mm",
                            "--set", "duration=0.5s", "--set", "settle=0.1s"))
    assert ours == theirs
    assert (ours["params"]["L1"], ours["params"]["L2"]) == (0.6 * 1.0, 1.0 - 0.6 * 1.0)


def columns(single, names):
    """The named outputs of a `simulate` dict (`peak_torque1` is `peak_torque[0]`)."""
    at = lambda name: single[name[:-1]][int(name[-1]) - 1] if name[:-1] in single else single[name]  # noqa: E731
    return [at(name) for name in names]


def test_simulate_many_equals_simulate_on_any_thread_count():
    fields = ["L1", "T1", "L2"]
    rows = np.array([[0.4, 0.002, 0.6], [1.0, 0.003, 0.8], [0.3, 0.0015, 1.2]])
    one = flexsa.simulate_many(rows, fields, threads=1)
    two = flexsa.simulate_many(rows, fields, threads=2)
    assert one.shape == (3, len(flexsa.OUTPUTS))
    assert np.array_equal(one, two)
    for row, outputs in zip(rows, one):
        single = flexsa.simulate(**dict(zip(fields, row.tolist())))
        assert outputs.tolist() == columns(single, flexsa.OUTPUTS)


def test_simulate_many_adds_the_joint_outputs_for_elastic_joints():
    path = ROOT / "studies" / "elastic-joints.json"
    y = flexsa.simulate_many(np.array([[0.8]]), ["L1"], study=path)
    assert y.shape == (1, len(flexsa.OUTPUTS) + len(flexsa.JOINT_OUTPUTS))
    single = flexsa.simulate(study=path, L1=0.8)
    assert y[0].tolist() == columns(single, flexsa.OUTPUTS + flexsa.JOINT_OUTPUTS)


def without_run(report):
    return {k: v for k, v in report.items() if k not in ("run", "provenance")}


def test_run_equals_the_command_line_and_the_store_round_trips(cli, tmp_path):
    path = ROOT / "studies" / "quick.json"
    cli("run", path, "-o", tmp_path / "cli.json", "--store", tmp_path / "cli.sqlite", "--no-html", "-q")
    theirs = json.loads((tmp_path / "cli.json").read_text())
    store = tmp_path / "py.sqlite"
    ours = flexsa.run(path, store=store, threads=2)
    assert without_run(ours) == without_run(theirs)
    # The store holds every evaluation, as the command line exports it.
    frame = flexsa.load_store(store)
    exported = pd.read_csv(io.StringIO(cli("export", store, "-o", "-")))
    pd.testing.assert_frame_equal(frame, exported)
    assert len(frame) == ours["sampling"]["evaluations"]
    # A second run resumes: nothing is computed again, the report is the same.
    again = flexsa.run(study("quick"), store=store, threads=1)
    assert again["run"]["evaluations_computed"] == 0
    assert without_run(again) == without_run(ours)


# The child installs Python's own SIGINT handler (KeyboardInterrupt), as an interactive Python
# or a notebook kernel has it: a process started in the background inherits SIGINT ignored, and
# Python then keeps it ignored.
STOPPED = """
import signal, sys, flexsa
signal.signal(signal.SIGINT, signal.default_int_handler)
try:
    flexsa.run(sys.argv[1], store=sys.argv[2], threads=1)
except KeyboardInterrupt:
    print("stopped")
    sys.exit(3)
print("finished")
"""


def test_ctrl_c_stops_a_run_and_keeps_what_finished(tmp_path):
    """SIGINT, as Ctrl-C in a notebook sends it: the run stops after the simulations in
    progress with KeyboardInterrupt, and the store keeps every finished evaluation."""
    store = tmp_path / "stopped.sqlite"
    child = subprocess.Popen(
        [sys.executable, "-c", STOPPED, str(ROOT / "studies" / "korayem2013.json"), str(store)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not store.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(2.0)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 3 and out.strip() == "stopped", (out, err)
    kept = flexsa.load_store(store)
    assert 0 < len(kept) < 14336


def test_a_failed_design_is_nan_with_a_warning_and_simulate_raises():
    """Two full turns of each joint in 10 ms: the links curl past what the nodes can follow
    (the command line's failed simulation, tests/cli.rs); the same in 2 s is an ordinary move."""
    fast = study("korayem2013")
    fast["model"]["fixed"]["theta_end"] = "720,720"
    with pytest.warns(RuntimeWarning, match="1 of 2 designs failed.*row 1: .*cannot resolve"):
        y = flexsa.simulate_many(np.array([[2.0], [0.01]]), ["duration"], study=fast)
    assert np.all(np.isfinite(y[0])) and np.all(np.isnan(y[1]))
    with pytest.raises(flexsa.RunError, match="cannot resolve the links' shape") as caught:
        flexsa.simulate(study=fast, duration=0.01)
    assert isinstance(caught.value, RuntimeError) and caught.value.exit_code == 1
