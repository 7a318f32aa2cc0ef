"""The matrix exponential of a run: :func:`synth.model.matrix_exponential.expm` against ``scipy.linalg.expm``.

Run from the repository root::

    python benchmarks/bench_expm.py                 # 201 walls, 20 rounds
    python benchmarks/bench_expm.py --rounds 50

A run takes one exponential ``expm(Ts [[A, B], [0, 0]])`` per wall of the sampled
loop's check (201 on its log grid, plus the edges' bisection) and one per exported
block. This prints

1. the median time of one exponential [us] over the walls of the seed's check grid
   (the seed's rig: 6 kg on one base mode, Ts = 1 ms), NumPy's one by one, NumPy's
   as one stack of the 201 (as the check takes them) and SciPy's one by one, and the
   ratios to SciPy's, in this process;
2. the import of ``scipy.linalg`` in a fresh process after NumPy [s], median of 5,
   which NumPy's exponential spares every run;
3. the largest relative difference between the two on those matrices.

Nothing here asserts on timings. Units: seconds unless marked.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np


def _matrices(sample_time: float) -> list[np.ndarray]:
    from synth.model.contact_plant import mass_state_space

    out = []
    for wall in np.geomspace(1e2, 1e7, 201):
        a, b, _ = mass_state_space(6.0, np.array([[11.97, 20.0, 3e5]]), float(wall), 0.0)
        n = a.shape[0]
        em = np.zeros((n + 1, n + 1))
        em[:n, :n], em[:n, n:] = a, b
        out.append(em * sample_time)
    return out


def _per_call(fn, mats: list[np.ndarray], rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        for m in mats:
            fn(m)
        times.append((time.perf_counter() - t) / len(mats))
    return statistics.median(times)


def _scipy_import() -> float:
    code = "import numpy, time; t = time.perf_counter(); import scipy.linalg; print(time.perf_counter() - t)"
    return statistics.median(float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout) for _ in range(5))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=20, help="passes over the 201 walls (default 20)")
    args = ap.parse_args(argv)
    import scipy.linalg as sl

    from synth.model.matrix_exponential import expm

    mats = _matrices(1e-3)
    ours, theirs = _per_call(expm, mats, args.rounds), _per_call(sl.expm, mats, args.rounds)
    stack = np.array(mats)
    stacked = _per_call(lambda _: expm(stack), [stack], args.rounds) / len(mats)
    worst = max(float(np.abs(expm(m) - sl.expm(m)).max() / np.abs(sl.expm(m)).max()) for m in mats)
    imp = _scipy_import()
    print(f"one exponential, {len(mats)} walls x {args.rounds} rounds: NumPy {ours * 1e6:.1f} us ({ours / theirs:.2f}x SciPy), NumPy stacked {stacked * 1e6:.1f} us ({stacked / theirs:.2f}x), SciPy {theirs * 1e6:.1f} us")
    print(f"import scipy.linalg after NumPy (fresh process, median of 5): {imp:.3f} s = {imp / theirs:.0f} of SciPy's exponentials")
    print(f"largest relative difference on these matrices: {worst:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
