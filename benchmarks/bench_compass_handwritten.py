"""The compass gait on a hand-written compiled integrator (closed-form equations, the same
DOP853 tableau) beside pdwctl's generic engine, at the same accuracy.

Run: python benchmarks/bench_compass_handwritten.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import closed_form_compass as cf  # noqa: E402

from pdwctl.config import load_experiment  # noqa: E402
from pdwctl.walker import hybrid as hy  # noqa: E402
from pdwctl.walker.engine import Engine  # noqa: E402
from pdwctl.walker.params import SimSettings  # noqa: E402


def median_us(setup, fn, repeat: int = 500) -> float:
    """Median time of fn(*setup()), the setup (fresh state and parameters) not timed."""
    fn(*setup())
    ts = []
    for _ in range(repeat):
        args = setup()
        t0 = time.perf_counter()
        fn(*args)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e6)


def main() -> None:
    s0 = np.array([0.2186689, -0.3233889, -1.0918271, -0.3771805])  # the fixed point
    p = cf.goswami_parameters()
    exp = load_experiment(ROOT / "experiments" / "compass-gait.yaml")
    for rtol, atol in ((1e-9, 1e-10), (1e-10, 1e-11)):
        settings = SimSettings(**{**exp.to_settings().__dict__, "rtol": rtol, "atol": atol})
        eng = Engine(exp.to_walker(), settings)

        def ours_setup(eng: Engine = eng) -> tuple:
            return eng.start(s0)

        def ours(y: np.ndarray, par: np.ndarray, eng: Engine = eng) -> None:
            eng.step(y, 0.0, par, exp.actions.array(), np.zeros(3))

        def hand_setup() -> tuple:
            return (s0.copy(),)

        def hand_written(s: np.ndarray, rtol: float = rtol, atol: float = atol) -> None:
            cf.walk_step(s, p, rtol, atol, 0.05)

        buffers = (
            *eng.no_record(),
            0,
            np.zeros(3),
            np.zeros(3, dtype=np.int64),
            np.zeros((3, 2, 7)),
        )

        def compiled(
            y: np.ndarray, par: np.ndarray, eng: Engine = eng, buffers: tuple = buffers
        ) -> None:
            hy.walk_step(
                y,
                0.0,
                par,
                exp.actions.array(),
                np.zeros(3),
                eng.limits,
                eng.iopt,
                eng.fopt,
                *buffers,
            )

        hand = median_us(hand_setup, hand_written)
        gen = median_us(ours_setup, ours)
        core = median_us(ours_setup, compiled)
        print(f"rtol {rtol:g}: compiled walk_step {core:6.1f} µs/step, ratio {core / hand:.2f}")
        print(
            f"rtol {rtol:g}: hand-written {hand:6.1f} µs/step, Engine.step {gen:6.1f} µs/step,"
            f" ratio {gen / hand:.2f}"
        )


if __name__ == "__main__":
    main()
