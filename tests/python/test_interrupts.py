"""Ctrl-C stops every batched call within 0.5 s (issue: a batch of 2 M poses in worst_case ignored
it for 39 s). The batch loops run in C++ with the GIL released and look at Python's signal
handlers every 50 ms (python/src/bindings.hpp, InterruptCheck)."""

import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    import numpy as np
    import pkmsens

    m = pkmsens.Orthoglide()
    tol = pkmsens.Tolerances(length=0.05, angle=1e-4, parameters="paper")
    calls = {
        "worst_case": lambda P: m.worst_case(P, tol),
        "linkage_sensitivity": lambda P: m.linkage_sensitivity(P),
        "dvm": lambda P: m.dvm(P),
    }
    name = sys.argv[1]
    n = 4_000_000  # far more than 0.5 s of work on any machine
    P = np.zeros((n, 3))
    fired = []

    def interrupt():
        fired.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    threading.Timer(0.3, interrupt).start()
    start = time.perf_counter()
    try:
        calls[name](P)
        print("finished", time.perf_counter() - start)
    except KeyboardInterrupt:
        print("interrupted", time.perf_counter() - fired[0])
    """
)


@pytest.mark.parametrize("call", ["worst_case", "linkage_sensitivity", "dvm"])
def test_ctrl_c_stops_a_batch_within_half_a_second(call):
    out = subprocess.run([sys.executable, "-c", SCRIPT, call], capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    word, seconds = out.stdout.split()
    assert word == "interrupted", out.stdout
    assert float(seconds) < 0.5, out.stdout
