"""Heavy calls release the GIL, and Ctrl-C interrupts them (KeyboardInterrupt) without harm."""
import os
import signal
import threading
import time

import pytest

import mskstab

# One simulation of about a quarter of a second on this machine: 100 s of simulated time.
LONG = ["scenario.t_final=100", "solver.sample=0.1"]
# A convergence map that takes tens of seconds uninterrupted.
BASIN = ["basin.delay_points=12", "basin.grid_spacing=0.02", "basin.min_spacing=0.005", "basin.t_final=5"]


def timed(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def test_python_runs_while_a_simulation_runs():
    done = threading.Event()
    worker = threading.Thread(target=lambda: (mskstab.simulate(overrides=LONG), done.set()))
    counter = 0
    worker.start()
    while not done.is_set():
        counter += 1
    worker.join()
    # With the GIL held for the whole call the loop would barely move; released, it spins freely.
    assert counter > 10_000, counter


def test_two_threads_simulate_faster_than_one_after_the_other():
    cores = os.cpu_count() or 1
    if cores < 2:
        pytest.skip("needs two cores")
    ratios = []
    for _ in range(8):  # the machine may be shared: the best of a few attempts
        serial = timed(lambda: (mskstab.simulate(overrides=LONG), mskstab.simulate(overrides=LONG)))
        threads = [threading.Thread(target=mskstab.simulate, kwargs={"overrides": LONG}) for _ in range(2)]

        def parallel():
            for t in threads:
                t.start()
            for t in threads:
                t.join()

        ratios.append(timed(parallel) / serial)
        if ratios[-1] < 0.8:
            return
    load = os.getloadavg()[0]
    if load > cores - 0.5:  # other processes hold the cores: two threads cannot run at once
        pytest.skip(f"machine busy (load {load:.1f} on {cores} cores); parallel/serial times {ratios}")
    assert min(ratios) < 0.8, ratios


def test_ctrl_c_interrupts_a_long_call_and_the_next_call_works():
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        mskstab.basin(overrides=BASIN, threads=2)
    elapsed = time.perf_counter() - t0
    timer.join()
    assert elapsed < 5, elapsed  # stopped at a safe point, not run to the end
    run = mskstab.simulate()
    assert run.outcome.status == "settled"
    lk = mskstab.lk_map(overrides=["analysis.grid_spacing=0.05"], threads=2)
    assert len(lk.c26) > 0


def test_ctrl_c_stops_the_call_it_interrupts_and_no_other():
    # Issue 26: cancellation is per call. A basin runs in a second thread while the main thread's
    # basin is interrupted; the second finishes with the result it has alone.
    small = ["basin.delay_points=3", "basin.grid_spacing=0.04", "basin.min_spacing=0.02", "basin.t_final=5"]
    alone = mskstab.basin(overrides=small, threads=1).summary
    other = {}
    worker = threading.Thread(target=lambda: other.update(mskstab.basin(overrides=small, threads=1).summary))
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    worker.start()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        mskstab.basin(overrides=BASIN, threads=1)
    timer.join()
    worker.join()
    timings = {"wall_time", "sweep_time", "bisection_time", "time_per_simulation", "runs_per_second"}

    def without_timings(v):
        if isinstance(v, dict):
            return {k: without_timings(x) for k, x in v.items() if k not in timings}
        if isinstance(v, (list, tuple)):
            return [without_timings(x) for x in v]
        if hasattr(v, "tolist"):  # numpy arrays (NaN compared as a string)
            return [str(x) for x in v.ravel().tolist()]
        return v

    assert other, "the other thread's basin did not finish"
    assert without_timings(other) == without_timings(alone)


def test_two_threads_may_run_ipopt_at_once():
    # Ipopt's sequential MUMPS keeps process-wide state: the library runs one solve at a time.
    results = []

    def work():
        for _ in range(3):
            results.append(mskstab.design_force().summary["total_force"])

    threads = [threading.Thread(target=work) for _ in range(2)]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert len(results) == 6 and len(set(results)) == 1


@pytest.mark.parametrize("call", ["mskstab.potential_map(threads=2)", "mskstab.basin(threads=2)"])
def test_the_interpreter_exits_cleanly_while_a_daemon_thread_is_in_a_call(call):
    # Issue 25: the call's KeyboardInterrupt was printed as a traceback cut off by the exit.
    import subprocess
    import sys
    code = ("import threading, time, mskstab\n"
            f"threading.Thread(target=lambda: {call}, daemon=True).start()\n"
            "time.sleep(0.5)\n")
    for _ in range(3):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                           env=dict(os.environ))
        assert r.returncode == 0, r.stderr
        assert r.stderr == "", r.stderr
