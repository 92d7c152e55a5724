"""Issue 28's two speed targets, measured side by side in one process on this machine.

    python python/benches/targets.py [--repeats 3] [--skip-salib]

1. `flexsa.analyze` against SALib's `sobol.analyze` on the same Y: D = 6, N = 2^16, second
   order, 1000 resamples (the target: at least 100x faster).
2. `flexsa.simulate_many` on the 1,024 designs of a korayem2013 variant (N = 128, first order:
   D + 2 = 8 rows per base row), against `flexsa run` of the same study on the command line
   (model check and ratio off, so both run exactly those simulations) on 2 threads (the
   target: within 10 %).
Medians of the repeats (SALib once: it takes minutes); the command line's time is its whole
process, as a user waits for it.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import flexsa

ROOT = Path(__file__).resolve().parents[2]
BINARY = Path(os.environ.get("FLEXSA_BIN", ROOT / "target" / "release" / "flexsa"))


def median_time(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def analyze_target(repeats, skip_salib):
    d = 6
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    x = flexsa.sample(problem, 2**16, skip_values=1)
    a = np.array([0, 1, 4.5, 9, 99, 99])
    y = np.prod((np.abs(4 * x - 2) + a) / (1 + a), axis=1)  # Sobol's G function
    ours, times = median_time(lambda: flexsa.analyze(problem, y, num_resamples=1000, seed=1), repeats)
    print(f"flexsa.analyze D=6 N=2^16 second order 1000 resamples: median {ours:.2f} s ({', '.join(f'{t:.2f}' for t in times)})")
    if skip_salib:
        return
    from SALib.analyze import sobol

    start = time.perf_counter()
    sobol.analyze(problem, y, num_resamples=1000, seed=1)
    theirs = time.perf_counter() - start
    print(f"SALib sobol.analyze, same Y: {theirs:.1f} s; ratio {theirs / ours:.0f}x")


def simulate_target(repeats):
    study = json.loads((ROOT / "studies" / "korayem2013.json").read_text())
    study["name"] = "simulate-many-bench"
    study["sampling"].update(base_samples=128, second_order=False)
    study["analysis"].pop("estimator", None)
    study["report"] = {"ratio": False, "model_check": {"designs": 0}}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.json"
        path.write_text(json.dumps(study))
        design = Path(tmp) / "design.csv"
        subprocess.run([BINARY, "sample", path, "-o", design], check=True, capture_output=True)
        fields = design.read_text().splitlines()[0].split(",")
        rows = np.loadtxt(design, delimiter=",", skiprows=1)
        print(f"{len(rows)} designs of {fields}")
        report = Path(tmp) / "r.json"
        cli_args = [BINARY, "run", path, "-o", report, "--no-store", "--no-html", "-q", "--threads", "2"]
        cli, python = [], []
        for _ in range(repeats):  # alternated, so that the machine's load falls on both
            start = time.perf_counter()
            subprocess.run(cli_args, check=True, capture_output=True)
            cli.append(time.perf_counter() - start)
            start = time.perf_counter()
            y = flexsa.simulate_many(rows, fields, study=path, threads=2)
            python.append(time.perf_counter() - start)
        ours, theirs = statistics.median(python), statistics.median(cli)
        stored = json.loads(report.read_text())
        assert stored["sampling"]["evaluations"] == len(y)
        print(f"flexsa.simulate_many, 2 threads: median {ours:.2f} s ({', '.join(f'{t:.2f}' for t in python)})")
        print(f"flexsa run (whole process), 2 threads: median {theirs:.2f} s ({', '.join(f'{t:.2f}' for t in cli)})")
        print(f"simulate_many / command line: {ours / theirs:.3f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-salib", action="store_true")
    args = parser.parse_args()
    print(f"python {sys.version.split()[0]}, flexsa {flexsa.__version__}, {os.cpu_count()} cores")
    analyze_target(args.repeats, args.skip_salib)
    simulate_target(args.repeats)
