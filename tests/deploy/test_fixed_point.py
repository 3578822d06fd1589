"""The policy in integers, as the DSP evaluates it, against the float policy.

"The float policy" is train-fal's policy for the success rates, and the image's own tables in
double precision for the joint angles (the Q10 target state alone moves U by up to ~7 LSB
through the FIS's gain, which is the image format's resolution, not the device's arithmetic).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import experiment
from hypothesis import given, settings
from hypothesis import strategies as st

import pdwctl.deploy
from pdwctl import results
from pdwctl.deploy.export import export_image
from pdwctl.deploy.fixed import MU_ONE, FixedPointController, float_policy, memberships
from pdwctl.deploy.image import Controller, c_header, controller_of, decode
from pdwctl.learning.train_fal import greedy_controller
from pdwctl.policy.target import target_from
from pdwctl.walker.engine import Engine, simulate
from pdwctl.walker.record import expand
from pdwctl.walker.terrain import Terrain

LSB = 1 / 1024
FLOORS = [Terrain(kind="uniform", low=-0.01, high=0.01, seed=4242 + k) for k in range(50)]


@pytest.fixture(scope="module")
def image_controller(walking_policy) -> Controller:
    image, _ = export_image(walking_policy, created=0)
    return controller_of(decode(image))


@pytest.fixture(scope="module")
def engine() -> Engine:
    exp = experiment("paper-uneven")
    return exp.engine()


@given(st.integers(-(2**22), 2**22), st.integers(1, 2**16), st.integers(1, 2**16))
def test_integer_memberships_of_a_strong_partition_sum_to_one(e, left, right):
    mu = memberships(e, -left, 0, right)
    assert sum(mu) == MU_ONE and min(mu) >= 0 and mu.count(0) >= 1


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=4, max_size=4))
def test_offsets_stay_in_the_action_range(image_controller, theta):
    fx = FixedPointController(image_controller)
    u = fx.offsets(1, fx.state[0] / 1024 + np.array(theta))
    for k, vals in enumerate(fx.values):
        assert vals.min() <= u[k] <= vals.max()  # a convex combination, rounded


def test_q10_policy_walks_the_floors_the_float_policy_walks(
    walking_policy, image_controller, engine
):
    fal = results.read_fal(walking_policy)
    target = target_from(fal["gait"])
    trained = greedy_controller(fal["w"], fal["values"], fal["centres"], target)
    start = image_controller.gait_state[0]
    policies = {
        "q10": FixedPointController(image_controller).policy(),
        "trained": trained,
        "image tables, float": float_policy(image_controller),
    }
    ok = {name: 0 for name in policies}
    for floor in FLOORS:
        for name, pol in policies.items():
            ok[name] += simulate(engine, pol, start, floor, 20, record=False).steps >= 20
    assert 5 <= ok["trained"] <= 45, ok  # floors that tell policies apart, not all or none
    for name in ("trained", "image tables, float"):
        assert abs(ok["q10"] - ok[name]) <= 1, ok  # within 2 percentage points of 50 floors


def _joint_angles(engine, policy, start, floor):
    walk = simulate(engine, policy, start, floor, 10)
    ex = expand(walk)
    q = ex.q
    return walk, ex, np.c_[q[:, 5] - q[:, 2], q[:, 5] - q[:, 3], q[:, 4] - q[:, 3]]


def _apart(a, b) -> tuple[float, float]:
    """How far two walks' first 10 steps are apart, in LSB: the section angles θ1, θ3 at the
    heel strikes both made, and the joint angles φ1, φ3, φ4 every millisecond both walks are
    in the same phase on the same stance leg."""
    (wa, ea, pa), (wb, eb, pb) = a, b
    n = min(wa.steps, wb.steps)
    section = np.abs(wa.post_heel[: n + 1, :2] - wb.post_heel[: n + 1, :2]).max()
    t = np.arange(0.0, min(ea.t[-1], eb.t[-1]), 0.001)
    i = np.searchsorted(ea.t, t, side="right") - 1
    j = np.searchsorted(eb.t, t, side="right") - 1
    same = (ea.phase[i] == eb.phase[j]) & (ea.stance_leg[i] == eb.stance_leg[j])
    return float(section / LSB), float(np.abs(pa[i] - pb[j])[same].max() / LSB)


def test_first_ten_steps_agree_to_the_encodings_resolution(image_controller, engine):
    """Every command the device sends is within one LSB of the float policy's, and on every
    floor its first 10 steps stay as close to the float policy's walk as walks whose commands
    differ from the float policy's by less than one LSB (the encoding's resolution) do:
    within the farthest of 6 such walks, or within one LSB."""
    fp = float_policy(image_controller)
    device = FixedPointController(image_controller).policy()
    worst_command = 0.0

    def float_checking_the_device(step, phase, y, ground):
        nonlocal worst_command
        a = fp(step, phase, y, ground)
        worst_command = max(worst_command, float(np.abs(device(step, phase, y, ground) - a).max()))
        return a

    def within_one_lsb(seed):
        dither = np.random.default_rng(seed)
        return lambda step, phase, y, ground: (
            fp(step, phase, y, ground) + dither.uniform(-LSB, LSB, 6)
        )

    start = image_controller.gait_state[0]
    rows = []
    for k, floor in enumerate(FLOORS):
        ref = _joint_angles(engine, float_checking_the_device, start, floor)
        dev = _apart(_joint_angles(engine, device, start, floor), ref)
        spread = np.max(
            [
                _apart(_joint_angles(engine, within_one_lsb(100 * k + j), start, floor), ref)
                for j in range(6)
            ],
            axis=0,
        )
        rows.append((*dev, *spread))
    rows = np.array(rows)
    assert worst_command <= LSB
    within = rows[:, :2] <= np.maximum(1.0, rows[:, 2:])
    assert within.all(), rows[~within.all(axis=1)].round(2)
    assert np.median(rows[:, 0]) <= 0.5  # the heel-strike states: mostly well inside one LSB


FIRMWARE = Path(pdwctl.deploy.__file__).parent / "firmware"
DRIVER = r"""
#include <stdio.h>
#include "tables.h"
#include "pdw_fis.h"
int main(void)
{
    pdw_tables t = {pdwc_gait, pdwc_partition, pdwc_phi_hip, pdwc_k_hip, pdwc_phi_knee, pdwc_rules};
    int phase;
    long v[4];
    while (scanf("%d %ld %ld %ld %ld", &phase, &v[0], &v[1], &v[2], &v[3]) == 5) {
        int32_t th[4] = {(int32_t)v[0], (int32_t)v[1], (int32_t)v[2], (int32_t)v[3]};
        int16_t a[6];
        pdw_action(&t, phase, th, a);
        printf("%d %d %d %d %d %d\n", a[0], a[1], a[2], a[3], a[4], a[5]);
    }
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_c_reference_computes_the_emulators_commands_bit_for_bit(
    image_controller, tmp_path, rng
):
    (tmp_path / "tables.h").write_text(c_header(image_controller))
    (tmp_path / "driver.c").write_text(DRIVER)
    exe = tmp_path / "fis"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            f"-I{FIRMWARE}",
            "-o",
            str(exe),
            str(tmp_path / "driver.c"),
            str(FIRMWARE / "pdw_fis.c"),
        ],
        check=True,
    )
    fx = FixedPointController(image_controller)
    cases = []
    for _ in range(3000):
        phase = int(rng.integers(1, 4))
        spread = rng.choice([0.02, 0.1, 0.5, 1e4])  # inside the triangles, beyond, saturating
        theta = fx.state[phase - 1] / 1024 + rng.normal(0.0, spread, 4)
        cases.append((phase, fx.read(theta)))
    cases.append((1, [2**31 - 1, -(2**31), 2**31 - 1, -(2**31)]))
    stdin = "".join(f"{p} {' '.join(map(str, m))}\n" for p, m in cases)
    out = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True)
    got = np.array([list(map(int, line.split())) for line in out.stdout.splitlines()])
    want = np.array([fx.action_raw(p, m) for p, m in cases])
    assert got.shape == want.shape == (len(cases), 6)
    np.testing.assert_array_equal(got, want)


def test_a_gait_alone_runs_on_the_device_exactly_as_in_float(learned_gait, engine):
    """The zero-offset action in every rule: U is exactly 0 in integers too, so the device's
    walk is the float walk to the last bit."""
    image, _ = export_image(learned_gait, created=0)
    ctrl = controller_of(decode(image))
    fx = FixedPointController(ctrl)
    assert not np.any([fx.offsets(p, fx.state[p - 1] / 1024 + 0.05) for p in (1, 2, 3)])
    floor = Terrain(kind="uniform", low=-0.005, high=0.005, seed=7)
    start = ctrl.gait_state[0]
    a = simulate(engine, fx.policy(), start, floor, 10, record=False)
    b = simulate(engine, float_policy(ctrl), start, floor, 10, record=False)
    assert a.steps == b.steps and np.array_equal(a.post_heel, b.post_heel)
