"""The measurement behind docs/performance.md's choice of the lockstep over a compiled kernel.

    pip install --target /tmp/numba_env numba && PYTHONPATH=/tmp/numba_env python benchmarks/compiled_kernel.py

numba is not a dependency of Deixis: this script is how the choice was measured, and runs only
where numba can be imported. It writes bench belief's single-trial update (all four modalities:
the words' unigram rows, a yes or no to an exact question, a pointing and a gaze ray, then the
normalisation; the same math as ``bench_belief.baseline_updates``) as one loop over the items,
compiled by numba, and prints what it costs: the import (which ``deixis`` would pay at every start
if the filter used it, or ``simulate`` on its first call), the first call's compilation, and
updates per second at 6, 70 and 1,000 items, beside the lockstep's batched numpy update
(``bench_belief.BatchedSteps``) measured in the same process.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np

SIGMA_G, P_G, SIGMA_E, P_E, THRESHOLD, P_L = 0.15, 0.1, 0.02, 0.8, 0.3, 0.95


def _units(vectors: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(vectors / np.linalg.norm(vectors, axis=1, keepdims=True))


def main() -> int:
    began = time.perf_counter()
    try:
        import numba
    except ImportError:
        print("numba is not installed: pip install --target /tmp/numba_env numba, then PYTHONPATH=/tmp/numba_env")
        return 1
    imported = time.perf_counter() - began
    import bench_belief

    @numba.njit(cache=False, fastmath=False)
    def update(log, word_rows, log_words, answer, units_g, dir_g, units_e, dir_e):  # pragma: no cover - compiled
        n = log.shape[0]
        far_cos = math.cos(THRESHOLD)
        peak_g = math.log(P_G / (SIGMA_G * math.sqrt(2 * math.pi)))
        peak_e = math.log(P_E / (SIGMA_E * math.sqrt(2 * math.pi)))
        best_g, best_e = -2.0, -2.0
        for i in range(n):
            cg = units_g[i, 0] * dir_g[0] + units_g[i, 1] * dir_g[1] + units_g[i, 2] * dir_g[2]
            ce = units_e[i, 0] * dir_e[0] + units_e[i, 1] * dir_e[1] + units_e[i, 2] * dir_e[2]
            best_g, best_e = max(best_g, cg), max(best_e, ce)
        top = -np.inf
        for i in range(n):
            total = answer[i]
            for w in word_rows:
                total += log_words[w, i]
            if best_g >= far_cos:
                cg = units_g[i, 0] * dir_g[0] + units_g[i, 1] * dir_g[1] + units_g[i, 2] * dir_g[2]
                theta = math.acos(min(1.0, max(-1.0, cg)))
                total += peak_g - theta * theta / (2 * SIGMA_G**2)
            if best_e >= far_cos:
                ce = units_e[i, 0] * dir_e[0] + units_e[i, 1] * dir_e[1] + units_e[i, 2] * dir_e[2]
                theta = math.acos(min(1.0, max(-1.0, ce)))
                total += peak_e - theta * theta / (2 * SIGMA_E**2)
            log[i] += total
            top = max(top, log[i])
        s = 0.0
        for i in range(n):
            log[i] -= top
            s += math.exp(log[i])
        s = math.log(s)
        for i in range(n):
            log[i] -= s

    print(f"import numba: {imported * 1000:.0f} ms")
    for n in (6, 70, 1000):
        model = bench_belief.build_model(n)
        pool = bench_belief.observation_pool(model, np.random.default_rng(0))
        world = model.world
        m = world.word_matrix
        log_words = np.log((m + 0.2) / (m.sum(axis=0) + 0.2 * len(world.vocabulary)))
        answer = np.log(np.where(np.arange(n) == 0, 0.99, 0.01))
        prepared = []
        for speech_o, gesture_o, gaze_o in pool:
            rows = np.array([world.word_index[w] for w in speech_o.data["words"] if w in world.word_index])
            g, e = (np.array(o.data["direction"], dtype=float) for o in (gesture_o, gaze_o))
            prepared.append((rows, g / np.linalg.norm(g), e / np.linalg.norm(e)))

        units_g, units_e = (_units(world.positions - origin) for origin in (world.hand, world.head))
        log = np.full(n, -np.log(n))
        began = time.perf_counter()
        update(log, prepared[0][0], log_words, answer, units_g, prepared[0][1], units_e, prepared[0][2])
        compiled = time.perf_counter() - began
        steps = 200_000 if n < 100 else 20_000
        began = time.perf_counter()
        for k in range(steps):
            rows, g, e = prepared[k % len(prepared)]
            update(log, rows, log_words, answer, units_g, g, units_e, e)
        kernel = (time.perf_counter() - began) / steps
        batched = bench_belief.BatchedSteps(model, pool)
        batched.run(batched.batch)
        began = time.perf_counter()
        batched.run(50 * batched.batch)
        lockstep = (time.perf_counter() - began) / (50 * batched.batch)
        first = f"first call (compiling) {compiled * 1000:.0f} ms; " if n == 6 else ""
        print(
            f"{n:>5} items: {first}numba kernel, one trial a call: {1 / kernel:>10,.0f} updates/s; "
            f"lockstep numpy, {batched.batch:,} trials a step: {1 / lockstep:>10,.0f} updates/s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
