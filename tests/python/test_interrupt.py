"""Ctrl-C ends a relaxation at its next check and raises KeyboardInterrupt with the state reached; the GIL is released while relaxing; progress goes to the
callback only, and an exception raised by the callback ends the relaxation."""
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

import packrelax
from conftest import SAMPLE, SAMPLE_OPTIONS

# A relaxation that does not end by itself within the test: the force target is beyond reach, so
# the DEM runs towards its 20 000 000-step limit (minutes) unless it is stopped.
CHILD = textwrap.dedent("""
    import signal, sys
    import packrelax
    p = packrelax.read_packing(sys.argv[1], length_unit="d", diameter=1)
    said = []
    def progress(report):
        if "step" in report and not said:
            said.append(1)
            print("running", flush=True)
    try:
        packrelax.relax(p, mode=sys.argv[2], max_force_ratio=1e-14, hybrid_switch_ratio=1e-14,
                        progress=progress, progress_every_checks=5, out=sys.argv[3])
        print("returned", flush=True)
    except KeyboardInterrupt as e:
        assert type(e) is KeyboardInterrupt
        s = e.state
        print("interrupted", s.status, s.summary["status"], len(s.positions), flush=True)
        print("handler", signal.getsignal(signal.SIGINT) is signal.default_int_handler, flush=True)
        if len(sys.argv) > 4:
            raise
""")


def run_child(mode, out, *extra):
    env = dict(os.environ)
    child = subprocess.Popen([sys.executable, "-c", CHILD, SAMPLE, mode, str(out), *extra], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    assert child.stdout.readline().strip() == "running"
    child.send_signal(signal.SIGINT)
    stdout, stderr = child.communicate(timeout=120)
    return child.returncode, stdout, stderr


@pytest.mark.parametrize("mode", ["explicit", "hybrid"])
def test_sigint_raises_keyboard_interrupt_with_the_state(mode, tmp_path):
    rc, stdout, stderr = run_child(mode, tmp_path / "run")
    assert rc == 0, stderr
    lines = stdout.splitlines()
    assert lines[0] == "interrupted interrupted interrupted 2300", stdout
    assert lines[1] == "handler True", stdout
    # The run directory of the interrupted run is written, as the CLI writes it.
    assert (tmp_path / "run" / "summary.json").exists()
    assert (tmp_path / "run" / "checkpoint.bin").exists()


def test_uncaught_interrupt_ends_the_interpreter_as_ctrl_c_does(tmp_path):
    rc, stdout, stderr = run_child("explicit", tmp_path / "run", "reraise")
    assert stdout.startswith("interrupted interrupted"), stdout
    assert rc == -signal.SIGINT, (rc, stderr)
    assert "KeyboardInterrupt: interrupted by signal 2 at step" in stderr, stderr


def test_gil_is_released_while_relaxing(sample):
    done = []
    worker = threading.Thread(target=lambda: done.append(packrelax.relax(sample, mode="explicit")))
    worker.start()
    ticks = 0
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert done and done[0].converged
    # ~2 s of relaxation: the main thread ran all along (it would wait for the GIL otherwise).
    assert ticks > 100, ticks


def test_silent_without_callback(sample, capfd):
    packrelax.relax(sample, mode="hybrid")
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_callback_gets_every_stage(sample):
    reports = []
    state = packrelax.relax(sample, mode="hybrid", progress=reports.append, progress_every_checks=20)
    assert state.converged
    stages = {r["stage"] for r in reports}
    assert stages == {"explicit", "implicit"}, stages
    dem = [r for r in reports if "max_force_ratio" in r]
    assert dem and all(r["step"] > 0 for r in dem)
    assert any("line" in r for r in reports)


@pytest.mark.parametrize("mode", ["explicit", "implicit"])
def test_callback_exception_ends_the_relaxation(sample, mode):
    class Stop(Exception):
        pass

    calls = []

    def progress(report):
        calls.append(report)
        raise Stop

    t0 = time.monotonic()
    with pytest.raises(Stop):
        packrelax.relax(sample, mode=mode, max_force_ratio=1e-14, progress=progress, progress_every_checks=1)
    assert len(calls) == 1
    assert time.monotonic() - t0 < 60
