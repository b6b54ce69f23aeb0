"""Batched and per-call cost of the Python package, side by side with the same loop in Rust.

    python observer/python/benchmarks/bench.py [--states 100000] [--rounds 7]

1. Batched: `Model("aerobat").mass_coriolis_gravity` on N varying states from numpy arrays
   (validation, evaluation, new output arrays) against `Model._time_rust_loop`, the plain Rust
   loop `states.iter().map(mass_coriolis_gravity).collect::<Vec<_>>()` over the same states
   (typed configurations built beforehand, outside the timing). The two alternate, round by
   round, in one process; medians and their ratio are printed.
2. Per call: the median time of one single-state call from Python, minus the Rust time of
   the same evaluation when it, too, runs once per call from Python (`_time_rust_loop` on a
   batch of one, timed inside Rust: the kernel with the caches a single call leaves it), is
   the per-call overhead. Also printed: the overhead against the hot Rust loop over 64 states
   (as `aerobat bench` measures, a lower bound of the kernel's cost), and one call of a model
   whose evaluation costs almost nothing (double_pendulum gravity, one input array).
"""

import argparse
import json
import statistics
import time

import numpy as np
import numpy.typing as npt

import aerobat

Array = npt.NDArray[np.float64]


def rotations(rng: np.random.Generator, n: int) -> Array:
    """n random rotation matrices (from unit quaternions)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.ascontiguousarray(
        np.stack(
            [
                1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
            ],
            axis=1,
        ).reshape(n, 3, 3)
    )


def batch(model: aerobat.Model, n: int, seed: int) -> tuple[Array, Array, Array, Array]:
    rng = np.random.default_rng(seed)
    return (
        rotations(rng, n),
        rng.uniform(-1, 1, size=(n, 3)),
        rng.uniform(-1.5, 1.5, size=(n, model.nj)),
        rng.uniform(-5, 5, size=(n, model.nv)),
    )


def per_call(f: "object", args: tuple[Array, ...], calls: int, rounds: int) -> float:
    """Median seconds per call of f(*args) over `rounds` loops of `calls` calls."""
    assert callable(f)
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(calls):
            f(*args)
        times.append((time.perf_counter() - start) / calls)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description="Python vs Rust timing of the dynamics")
    parser.add_argument("--states", type=int, default=100_000)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    m = aerobat.Model("aerobat")

    big = batch(m, args.states, seed=1)
    py_times, rust_times = [], []
    for _ in range(args.rounds):
        start = time.perf_counter()
        out = m.mass_coriolis_gravity(*big)
        py_times.append(time.perf_counter() - start)
        del out
        rust_times.append(m._time_rust_loop(*big, reps=1)[0])
    py_med, rust_med = statistics.median(py_times), statistics.median(rust_times)

    # The same at 1,000 states, where the outputs (3.2 MB) stay in the caches and the cost is
    # the evaluation rather than fresh memory.
    mid = batch(m, 1_000, seed=3)
    buffers = (np.empty((1_000, 14, 14)), np.empty((1_000, 14, 14)), np.empty((1_000, 14)))

    def into_buffers(*state: Array) -> object:
        return m.mass_coriolis_gravity(*state, out=buffers)

    # Each call is timed on its own (about 1 ms), and the medians are taken over all calls: a
    # round's total would carry every preemption of this shared machine.
    py_mid, py_out, rust_mid = [], [], []
    for _ in range(args.rounds):
        for _ in range(50):
            py_mid.append(per_call(m.mass_coriolis_gravity, mid, 1, 1))
            py_out.append(per_call(into_buffers, mid, 1, 1))
        rust_mid.extend(m._time_rust_loop(*mid, reps=50))
    py_mid_med, rust_mid_med = statistics.median(py_mid), statistics.median(rust_mid)
    py_out_med = statistics.median(py_out)

    small = batch(m, 64, seed=2)
    one = tuple(np.ascontiguousarray(a[0]) for a in small)
    one_batch = tuple(np.ascontiguousarray(a[:1]) for a in small)
    single_py, rust_cold, rust_hot = [], [], []
    for _ in range(args.rounds):
        single_py.append(per_call(m.mass_coriolis_gravity, one, 20_000, 1))
        # The same state, one Rust evaluation per call from Python: the kernel runs with the
        # caches as a single call leaves them (its 57 KB of code is not hot in L1).
        rust_cold.append(statistics.median(m._time_rust_loop(*one_batch, reps=1)[0] for _ in range(5_000)))
        rust_hot.append(statistics.median(m._time_rust_loop(*small, reps=501)) / 64)
    single_med = statistics.median(single_py)
    cold_med, hot_med = statistics.median(rust_cold), statistics.median(rust_hot)

    dp = aerobat.Model("double_pendulum")
    theta = np.array([0.3, -0.2])
    trivial = per_call(dp.gravity, (theta,), 50_000, args.rounds)

    report = {
        "batched_states": args.states,
        "batched_python_s": py_med,
        "batched_rust_loop_s": rust_med,
        "batched_ratio": py_med / rust_med,
        "batched_python_ns_per_state": 1e9 * py_med / args.states,
        "batched_rust_ns_per_state": 1e9 * rust_med / args.states,
        "batched_1000_python_ns_per_state": 1e9 * py_mid_med / 1000,
        "batched_1000_rust_ns_per_state": 1e9 * rust_mid_med / 1000,
        "batched_1000_ratio": py_mid_med / rust_mid_med,
        "batched_1000_out_python_ns_per_state": 1e9 * py_out_med / 1000,
        "batched_1000_out_ratio": py_out_med / rust_mid_med,
        "single_call_python_ns": 1e9 * single_med,
        "rust_single_state_cold_ns": 1e9 * cold_med,
        "rust_ns_per_state_hot_64": 1e9 * hot_med,
        "single_call_overhead_ns": 1e9 * (single_med - cold_med),
        "single_call_overhead_vs_hot_ns": 1e9 * (single_med - hot_med),
        "double_pendulum_gravity_call_ns": 1e9 * trivial,
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
