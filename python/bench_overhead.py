#!/usr/bin/env python3
"""Overhead of one Python simulate call against the C++ call, measured in one run, three times.

    PYTHONPATH=build/release/python /usr/bin/python3 python/bench_overhead.py build/release/bench/bench

C++: Google Benchmark `simulate/fbff_rk4_1ms` (the paper's FB+FF run, RK4 at 1 ms = solver.step,
t_f = 2.5 s, warm simulator workspace). Python: mskstab.simulate(config) with the same configuration
built once (so: scenario build, a fresh simulator, the run, 251 trajectory samples, the worker
thread and the GIL release), and the same plus reading t, x and alpha as numpy arrays.
"""
import json
import subprocess
import sys
import timeit

import mskstab


def cpp_us(bench):
    out = subprocess.run([bench, "--benchmark_filter=^simulate/fbff_rk4_1ms$", "--benchmark_format=json",
                          "--benchmark_min_time=1"], capture_output=True, text=True, check=True).stdout
    b = json.loads(out)["benchmarks"][0]
    return b["real_time"] * {"us": 1, "ms": 1e3, "ns": 1e-3}[b["time_unit"]]


def python_us(f, number=300):
    return min(timeit.repeat(f, number=number, repeat=5)) / number * 1e6


def main():
    config = mskstab.Config()
    mskstab.simulate(config)  # warm up
    for k in range(3):
        c = cpp_us(sys.argv[1])
        p = python_us(lambda: mskstab.simulate(config))
        a = python_us(lambda: (lambda r: (r.t, r.x, r.alpha))(mskstab.simulate(config)))
        print(f"run {k + 1}: C++ {c:7.1f} us   Python simulate {p:7.1f} us ({p / c:.2f}x)   "
              f"with arrays {a:7.1f} us ({a / c:.2f}x)")


if __name__ == "__main__":
    main()
