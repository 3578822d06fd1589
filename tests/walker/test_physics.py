"""The walker's physics by its invariants: energy, momentum, constraints, symmetry."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import engine, experiment

from pdwctl.walker import dynamics as dyn
from pdwctl.walker import hybrid as hy
from pdwctl.walker import impacts as im
from pdwctl.walker import model as m
from pdwctl.walker.engine import simulate
from pdwctl.walker.record import expand
from pdwctl.walker.terrain import Terrain

ACTIONS = np.array([[7.0, 5.0, 1.0, 0.3, -0.2, -0.4]])


# the 1 kHz record: phases with many samples to drift over, and for the tests of the
# expansion's blocks and threads, several blocks of at least PARALLEL_ROWS rows in a few steps
DENSE = {"simulation.record_rate": 1000.0}


def random_states(eng, rng, n=100):
    y0, par = eng.start(np.array([0.3, -0.3, -1.5, -1.4]))
    par[m.P_K1 : m.P_K1 + 6] = ACTIONS[0]
    for _ in range(n):
        y = y0.copy()
        y[:6] += rng.normal(0.0, 0.3, 6)
        yield y, par


@pytest.mark.parametrize("name", ["paper-flat", "kneed-walker"])
def test_null_space_dynamics_equal_eq5_kkt_solve(name, rng):
    """The hot path's reduced solve gives eq. 5's q̈ and λ (the readable KKT form)."""
    eng = engine(experiment(name, **{"terrain.slope": 0.05}))
    for y, par in random_states(eng, rng):
        for knee in (m.KNEE_FREE, m.KNEE_LOCKED):
            if knee == m.KNEE_LOCKED:
                y[2], y[5] = y[1], y[4]
            q, qd = m.full_state(y, par)
            qdd_kkt, lam_kkt = dyn.accelerations(q, qd, par, knee)
            qdd, lam = dyn.dynamics(y, par, knee)
            np.testing.assert_allclose(qdd, qdd_kkt, atol=1e-10)
            np.testing.assert_allclose(lam, lam_kkt, atol=1e-10)


def one_step(exp, **kw):
    eng = engine(exp)
    walk = simulate(
        eng, exp.actions.array(), exp.initial.section(), exp.terrain.to_terrain(), 1, **kw
    )
    return eng, walk, expand(walk)


def segments(walk):
    """Index arrays of the samples of each (step, phase) stretch of continuous motion."""
    key = walk.samples_step * 10 + walk.samples_phase
    for k in np.unique(key):
        yield np.flatnonzero(key == k)


def test_energy_conserved_inside_phases_without_dampers():
    # on a 1 ms grid, so that each phase has many samples to drift over
    undamped = {"actuators.hip_damping": 0.0, "actuators.knee_damping": 0.0}
    exp = experiment("paper-flat", **undamped, **DENSE)
    _, walk, ex = one_step(exp)
    total = ex.energy[:, :3].sum(axis=1)
    seen = 0
    for idx in segments(walk):
        drift = np.max(np.abs(total[idx] - total[idx[0]])) / abs(total[idx[0]])
        assert drift < 1e-8, (walk.samples_phase[idx[0]], drift)
        seen += idx.size > 50
    assert seen >= 2  # at least phases 1 and 2 are long enough to mean something


def test_energy_balance_closes_with_damper_dissipation():
    _, walk, ex = one_step(experiment("paper-flat"))
    assert walk.steps == 1
    total = ex.energy[:, :3].sum(axis=1)
    dissipated = ex.energy[:, 3]
    assert dissipated[-1] > 1e-3  # the dampers really take energy
    for idx in segments(walk):
        balance = total[idx] + dissipated[idx]
        assert np.max(np.abs(balance - balance[0])) / abs(total[idx[0]]) < 1e-8


def angular_momentum(walker, q, qd, point):
    bt = walker.body_table()
    p = bt.positions(q) - point
    v = bt.velocities(q, qd)
    spin = bt.inertia * qd[2:6][bt.angle]
    return float(np.sum(bt.mass * (p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0])) + spin.sum())


def kinetic(walker, q, qd):
    bt = walker.body_table()
    v = bt.velocities(q, qd)
    return 0.5 * float(
        np.sum(bt.mass * (v**2).sum(axis=1)) + np.sum(bt.inertia * qd[2:6][bt.angle] ** 2)
    )


@pytest.mark.parametrize("name", ["paper-flat", "kneed-walker", "compass-gait"])
def test_impacts_conserve_angular_momentum_about_the_contact(name):
    exp = experiment(name)
    eng, walk, ex = one_step(exp)
    assert walk.steps == 1
    w = eng.walker
    kinds = set()
    for j, kind in enumerate(walk.ev_kind):
        if kind == hy.EV_M:
            continue
        kinds.add(int(kind))
        par = walk.step_par[0]
        q0, qd0 = ex.ev_q[j, 0], ex.ev_qd[j, 0]
        q1, qd1 = ex.ev_q[j, 1], ex.ev_qd[j, 1]
        # knee strike: about the stance contact; heel strike: about the new one (q1 is in the
        # new stance leg's labels)
        point = np.array(m.stance_contact(q0 if kind == hy.EV_F else q1, par))
        l0 = angular_momentum(w, q0, qd0, point)
        l1 = angular_momentum(w, q1, qd1, point)
        assert abs(l1 - l0) < 1e-10 * max(1.0, abs(l0))
        assert kinetic(w, q1, qd1) < kinetic(w, q0, qd0)
    assert hy.EV_C in kinds


def test_constraints_hold_along_a_walk():
    exp = experiment("paper-flat")
    eng = engine(exp)
    walk = simulate(eng, exp.actions.array(), exp.initial.section(), Terrain(), 15)
    assert walk.steps == 15
    ex = expand(walk)
    r, d = eng.walker.foot_radius, eng.walker.arc_centre_distance
    u1 = np.stack([-np.sin(ex.q[:, 2]), np.cos(ex.q[:, 2])], axis=1)
    centre = ex.q[:, :2] - d * u1
    assert np.max(np.abs(centre[:, 1] - r - ex.foothold[:, 1])) < 1e-9  # arc on the ground
    assert np.max(np.abs(ex.q[:, 5] - 0.5 * (ex.q[:, 2] + ex.q[:, 3]))) < 1e-12  # bisector
    locked = ex.phase == 3
    assert np.max(np.abs(ex.q[locked, 4] - ex.q[locked, 3])) < 1e-12  # knee lock
    # rolling without slip: the material contact point is at rest
    vx = ex.qd[:, 0] + (d * np.cos(ex.q[:, 2]) + r) * ex.qd[:, 2]
    vy = ex.qd[:, 1] + d * np.sin(ex.q[:, 2]) * ex.qd[:, 2]
    assert max(np.max(np.abs(vx)), np.max(np.abs(vy))) < 1e-9
    # each heel strike lands the new foot's arc on the floor: the contacts chain exactly
    xs = walk.step_par[:, m.P_CY]
    assert np.max(np.abs(xs - r)) < 1e-9


def mirror(y):
    out = y.copy()
    out[:6] = -y[:6]
    return out


def test_left_right_mirror_symmetry(rng):
    """Reflecting x → −x maps the dynamics and the impacts onto themselves."""
    exp = experiment("paper-flat", **{"terrain.slope": 0.04})
    eng = engine(exp)
    mirrored = engine(experiment("paper-flat", **{"terrain.slope": -0.04}))
    for y, par in random_states(eng, rng, 40):
        mpar = mirrored.base.copy()
        mpar[m.P_CX], mpar[m.P_CY], mpar[m.P_TH1P] = -par[m.P_CX], par[m.P_CY], -par[m.P_TH1P]
        mpar[m.P_K1 : m.P_K1 + 3] = par[m.P_K1 : m.P_K1 + 3]
        mpar[m.P_PHI1 : m.P_PHI1 + 3] = -par[m.P_PHI1 : m.P_PHI1 + 3]
        for knee in (m.KNEE_FREE, m.KNEE_LOCKED):
            qdd, lam = dyn.dynamics(y, par, knee)
            mqdd, mlam = dyn.dynamics(mirror(y), mpar, knee)
            np.testing.assert_allclose(mqdd, [-qdd[0], qdd[1], *(-qdd[2:])], atol=1e-10)
            np.testing.assert_allclose(mlam, [-lam[0], lam[1], -lam[2], -lam[3]], atol=1e-10)
        y[2], y[5] = y[1], y[4]
        _, qdp, pt, pn = im.heel_strike_impact(y, par)
        _, mqdp, mpt, mpn = im.heel_strike_impact(mirror(y), mpar)
        np.testing.assert_allclose(mqdp, [-qdp[0], qdp[1], *(-qdp[2:])], atol=1e-10)
        assert mpn == pytest.approx(pn, abs=1e-10)
        assert mpt == pytest.approx(-pt, abs=1e-10)


def test_which_physical_leg_stands_does_not_change_the_motion():
    exp = experiment("paper-flat")
    eng = engine(exp)
    a = simulate(eng, exp.actions.array(), exp.initial.section(), Terrain(), 3, stance_leg=0)
    b = simulate(eng, exp.actions.array(), exp.initial.section(), Terrain(), 3, stance_leg=1)
    np.testing.assert_array_equal(a.samples_y, b.samples_y)
    np.testing.assert_array_equal(expand(a).stance_leg, 1 - expand(b).stance_leg)


@pytest.mark.parametrize("name", ["paper-flat", "kneed-walker"])
def test_post_impact_contact_velocity_is_zero(name):
    exp = experiment(name)
    eng, walk, _ = one_step(exp)
    par = walk.step_par[0]
    j = int(np.flatnonzero(walk.ev_kind == hy.EV_C)[0])
    q, qdp, _, pn = im.heel_strike_impact(walk.ev_y[j, 0], par)
    r, d, gam = eng.walker.foot_radius, eng.walker.arc_centre_distance, eng.walker.slope
    # the new stance foot's material contact point, from the 6-coordinate impact solution
    vx = qdp[0] + (d * np.cos(q[3]) + r * np.cos(gam)) * qdp[3]
    vy = qdp[1] + (d * np.sin(q[3]) - r * np.sin(gam)) * qdp[3]
    assert abs(vx) < 1e-12 and abs(vy) < 1e-12
    assert qdp[4] == pytest.approx(qdp[3], abs=1e-12)  # knees held locked through the impact
    assert qdp[5] == pytest.approx(0.5 * (qdp[2] + qdp[3]), abs=1e-12)
    assert pn > 0  # the ground pushes
    if name == "paper-flat":
        f = int(np.flatnonzero(walk.ev_kind == hy.EV_F)[0])
        y1, _, _ = im.knee_strike_impact(walk.ev_y[f, 0], par)
        _q1, qd1 = m.full_state(y1, par)
        _, qd_raw = m.full_state(walk.ev_y[f, 0], par)
        assert y1[5] == pytest.approx(y1[4], abs=1e-12)  # the knee stops dead
        assert np.abs(qd1 - qd_raw).max() > 1e-3  # and the impact changed the motion


@pytest.mark.parametrize("name", ["paper-flat", "compass-gait", "kneed-walker"])
def test_compiled_step_matches_the_scipy_reference(name):
    """The compiled DOP853 and event locator against scipy's solve_ivp on the same source."""
    from scipy_reference import walk_step_reference

    exp = experiment(name, **{"simulation.rtol": 1e-11, "simulation.atol": 1e-12})
    eng = engine(exp)
    out = []
    for fn in (hy.walk_step, walk_step_reference):
        y, par = eng.start(exp.initial.section())
        ev_t, ev_k, ev_y = np.zeros(3), np.zeros(3, dtype=np.int64), np.zeros((3, 2, 7))
        res = fn(
            y,
            0.0,
            par,
            exp.actions.array(),
            np.zeros(3),
            eng.limits,
            eng.iopt,
            eng.fopt,
            *eng.no_record(),
            0,
            ev_t,
            ev_k,
            ev_y,
        )
        out.append((res, ev_t))
    (a, ta), (b, tb) = out
    assert a[0] == b[0] == hy.OK
    np.testing.assert_allclose(a[2], b[2], atol=1e-9)
    np.testing.assert_allclose(ta, tb, atol=1e-10)


def test_events_are_located_on_their_guards():
    exp = experiment("paper-flat")
    _eng, walk, _ex = one_step(exp)
    par = walk.step_par[0]
    for j, kind in enumerate(walk.ev_kind):
        y = walk.ev_y[j, 0]
        if kind == hy.EV_M:
            assert abs(y[0] - y[1]) < 1e-10
        elif kind == hy.EV_F:
            assert abs(y[2] - y[1]) < 1e-10
        else:
            q, _ = m.full_state(y, par)
            assert abs(m.swing_clearance(q, par, 0.0)) < 1e-10


def test_ground_force_is_recorded_and_physical(paper):
    _, _walk, ex = one_step(paper)
    fx, fn = ex.ground_force[:, 0], ex.ground_force[:, 1]
    weight = engine(paper).walker.total_mass * 9.81
    assert fn.min() > 0
    assert np.mean(fn) == pytest.approx(weight, rel=0.15)  # on average it carries the robot
    assert np.max(np.abs(fx) / fn) < 0.8


def test_expand_compiled_over_all_samples_equals_the_model_sample_by_sample():
    """expand builds each (step, phase)'s parameters once and runs the samples compiled; an
    oracle per sample through the model's own functions must agree bit for bit, and the
    energies (which reuse the dynamics' cosines, cos(θi − θj) = ci cj + si sj) to rounding."""
    from conftest import experiment

    from pdwctl.app.core import run_simulation
    from pdwctl.walker import model as m
    from pdwctl.walker.record import phase_par

    sim = run_simulation(experiment("paper-uneven"), 6)
    walk, ex = sim.walk, sim.expanded
    rng = np.random.default_rng(0)
    for i in rng.choice(walk.samples_t.size, size=40, replace=False):
        k, p = int(walk.samples_step[i]), int(walk.samples_phase[i])
        par, y = phase_par(walk, k, p), walk.samples_y[i]
        q, qd = m.full_state(y, par)
        knee = m.KNEE_LOCKED if p == 3 or abs(y[2] - y[1]) < 1e-14 else m.KNEE_FREE
        fx, fy, _ = dyn.ground_force(y, par, knee)
        np.testing.assert_array_equal(ex.q[i], q)
        np.testing.assert_array_equal(ex.qd[i], qd)
        np.testing.assert_array_equal(ex.ground_force[i], [fx, fy])
        np.testing.assert_allclose(ex.energy[i], [*m.energy(y, par), y[6]], rtol=1e-13, atol=1e-13)
        np.testing.assert_array_equal(ex.actuators[i], walk.step_actions[k][p - 1])
        contact_x = par[m.P_CX] - par[m.P_R] * np.sin(par[m.P_GAMMA])  # C⁺ − r n
        np.testing.assert_array_equal(ex.foothold[i], [contact_x, walk.heights[k + 1]])
        assert ex.stance_leg[i] == walk.step_stance[k]


@pytest.mark.parametrize(("name", "steps"), [("paper-flat", 6), ("paper-uneven", 20)])
def test_the_compiled_events_and_servo_work_equal_a_python_walk_through_them(name, steps):
    """event_states and servo_work run compiled; a plain loop over the events through the
    model's full_state and the actuators' ½ k (φ − φ̄)² must agree bit for bit, on a walk
    that reaches its step cap (flat) and on one that falls (the paper's uneven floor)."""
    from conftest import experiment

    from pdwctl.walker import hybrid as hy
    from pdwctl.walker import model as m
    from pdwctl.walker.record import _post_heel_par, event_states, servo_work

    walk = simulate(*_walker_args(experiment(name)), steps, record=False)
    assert walk.ev_t.size > 3 and (name == "paper-flat") == (walk.failure == "")
    ev_q, ev_qd = event_states(walk)
    for j in range(walk.ev_t.size):
        k, kind = int(walk.ev_step[j]), int(walk.ev_kind[j])
        after = walk.step_par[k]
        if kind == hy.EV_C:
            nxt = k + 1 < len(walk.step_par)
            after = walk.step_par[k + 1] if nxt else _post_heel_par(walk, j)
        for side, par in ((0, walk.step_par[k]), (1, after)):
            q, qd = m.full_state(walk.ev_y[j, side], par)
            np.testing.assert_array_equal(ev_q[j, side], q)
            np.testing.assert_array_equal(ev_qd[j, side], qd)

    def energies(q, a, leg):
        e = np.zeros(4)
        for i, (phi, k, bar) in enumerate(
            ((q[5] - q[2], a[0], a[3]), (q[5] - q[3], a[1], a[4]), (q[4] - q[3], a[2], a[5]))
        ):
            d = phi - bar
            e[(leg, 1 - leg, 3 - leg)[i]] = 0.5 * k * (d * d)
        return e

    for periodic in (False, True):
        pos = net = 0.0
        n = len(walk.step_actions)
        for j in range(walk.ev_t.size):
            k, kind = int(walk.ev_step[j]), int(walk.ev_kind[j])
            leg, acts = int(walk.step_stance[k]), walk.step_actions[k]
            if kind == hy.EV_C:
                if k + 1 >= n and not periodic:
                    continue
                nxt = walk.step_actions[k + 1 if k + 1 < n else 0][0]
                jump = energies(ev_q[j, 1], nxt, 1 - leg) - energies(ev_q[j, 0], acts[2], leg)
            else:
                old, new = (0, 1) if kind == hy.EV_M else (1, 2)
                new = 2 if walk.knee_locked else new
                jump = energies(ev_q[j, 1], acts[new], leg) - energies(ev_q[j, 0], acts[old], leg)
            pos += float(np.clip(jump, 0.0, None).sum())
            net += float(jump.sum())
        assert servo_work(walk, expand(walk), periodic) == (pos, net)
        assert pos > 0.0


def test_the_streamed_trajectory_is_the_expansion_in_memory(tmp_path):
    """write_trajectory streams the samples a block at a time; with blocks that do not divide
    the record, every dataset must still be the in-memory expansion's, bit for bit (gzip:
    chunked datasets, the blocks crossing their chunks)."""
    import h5py
    from conftest import experiment

    from pdwctl import results
    from pdwctl.walker.record import Expansion

    walk = simulate(*_walker_args(experiment("paper-uneven", **DENSE)), 3)
    stream = Expansion(walk)
    stream.block_rows = 101
    assert stream.n > 4 * stream.block_rows
    with h5py.File(tmp_path / "t.h5", "w") as f:
        results.write_trajectory(f, stream, walk, {"steps": walk.steps}, "gzip")
    whole = expand(walk)
    with h5py.File(tmp_path / "t.h5") as f:
        g = f["trajectory"]
        for name in ("t", "q", "qd", "phase", "stance_leg", "actuators", "foothold", "energy"):
            np.testing.assert_array_equal(g[name][()], getattr(whole, name), err_msg=name)
        np.testing.assert_array_equal(g["ground_force"][()], whole.ground_force)
        np.testing.assert_array_equal(f["events/q_plus"][()], whole.ev_q[:, 1])


@pytest.mark.parametrize(("name", "steps"), [("compass-gait", 4), ("paper-uneven", 12)])
def test_the_compiled_segments_are_the_python_ones(name, steps):
    """Expansion finds each sample's segment and each segment's parameters in compiled code;
    they must be ``segments`` and ``phase_par``'s, bit for bit (a walk that ends in a fall,
    whose last step has no next one, included)."""
    from conftest import experiment

    from pdwctl.walker.record import Expansion, phase_par
    from pdwctl.walker.record import segments as sample_segments

    walk = simulate(*_walker_args(experiment(name)), steps)
    ex = Expansion(walk)
    keys = walk.samples_step * 3 + walk.samples_phase  # a new segment wherever the key changes
    np.testing.assert_array_equal(ex._which, np.cumsum(np.r_[True, keys[1:] != keys[:-1]]) - 1)
    np.testing.assert_array_equal(sample_segments(walk), ex._which)
    first = np.r_[True, ex._which[1:] != ex._which[:-1]]
    pars = [
        phase_par(walk, int(k), int(p))
        for k, p in zip(walk.samples_step[first], walk.samples_phase[first], strict=True)
    ]
    assert ex._pars.tobytes() == np.array(pars).tobytes()
    # each segment's contact x, C⁺ − r n, as the scalar formula gives it (the sine is taken
    # once per slope, as a NumPy scalar)
    xs = [p[m.P_CX] - p[m.P_R] * np.sin(p[m.P_GAMMA]) for p in pars]
    assert ex._foot[:, 0].tobytes() == np.array(xs).tobytes()


def test_the_expansion_in_two_threads_is_the_expansion_in_one(monkeypatch):
    """Expansion runs half of a large block in a helper thread: every output of every block,
    blocks of an odd number of rows and a last one too small to split included, must be what
    one thread writes for the whole record in one block, bit for bit."""
    from conftest import experiment

    from pdwctl.walker import record as sim

    walk = simulate(*_walker_args(experiment("compass-gait", **DENSE)), 12)
    ex = sim.Expansion(walk)
    names = ("q", "qd", "ground_force", "energy", "actuators", "foothold", "stance_leg")
    monkeypatch.setattr(sim, "expand_threads", lambda: 1)
    whole = ex.block(0, ex.n)
    ex.block_rows = (ex.n - 101) // 2 | 1  # two blocks of an odd size, then 101 or 102 rows
    monkeypatch.setattr(sim, "expand_threads", lambda: 2)  # even on a one-core machine
    blocks = [(lo, {k: getattr(b, k).copy() for k in names}) for lo, b in ex.blocks()]
    assert [lo for lo, _ in blocks] == [0, ex.block_rows, 2 * ex.block_rows]
    assert ex.block_rows > sim.PARALLEL_ROWS > ex.n - 2 * ex.block_rows
    for k in names:
        got = np.concatenate([b[k] for _, b in blocks])
        assert got.tobytes() == getattr(whole, k).tobytes(), k


def test_blocks_expanded_while_the_walk_goes_on_are_the_final_ones(monkeypatch):
    """The CLI's simulate expands its record's first blocks in a helper thread from
    snapshots of the walk taken after completed steps: every block, those taken from the
    helper and those expanded at the end, must be the plain expansion's, bit for bit."""
    from conftest import experiment

    from pdwctl.walker import record as sim

    monkeypatch.setattr(sim.Expansion, "block_rows", 1001)  # a block about every 1.4 steps
    monkeypatch.setattr(sim.ExpansionAhead, "max_blocks", 4)  # and more blocks than it holds
    taken = []
    take = sim.ExpansionAhead.take

    def counted(self, lo, hi):
        taken.append(take(self, lo, hi))
        return taken[-1]

    monkeypatch.setattr(sim.ExpansionAhead, "take", counted)
    args = _walker_args(experiment("compass-gait", **DENSE))
    names = ("q", "qd", "ground_force", "energy", "actuators", "foothold", "stance_leg")

    def blocks(ex):
        return [(lo, b"".join(getattr(b, k).tobytes() for k in names)) for lo, b in ex.blocks()]

    ahead = sim.ExpansionAhead()
    walk = simulate(*args, 9, ahead=ahead)
    with_help = blocks(sim.Expansion(walk, ahead))
    plain = blocks(sim.Expansion(simulate(*args, 9)))
    assert len(plain) > 6 and with_help == plain
    assert sum(t is not None for t in taken) == 4  # the helper's blocks were used


def _walker_args(exp):

    eng = exp.engine()
    return eng, exp.actions.array(), exp.initial.section(), exp.terrain.to_terrain()


def test_the_vendored_dop853_tableau_is_scipys():
    """The integrator's tableau is vendored (no private scipy import); it must stay scipy's."""
    from scipy.integrate._ivp import dop853_coefficients as theirs

    from pdwctl.walker.vendor import dop853 as ours

    for name in ("A", "B", "C", "D", "E3", "E5"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=name)
    assert (ours.N_STAGES, ours.N_STAGES_EXTENDED) == (theirs.N_STAGES, theirs.N_STAGES_EXTENDED)


def test_a_cold_compile_cache_is_told_apart_from_a_warm_one(tmp_path):
    """The first run says it compiles: cold means no index numba would read for the walker's
    sources (filed under <folder>_<sha1 of the folder's path in the package>, so that a
    checkout and an installed copy share them)."""
    import hashlib
    import os
    import subprocess
    import sys
    from pathlib import Path

    probe = (
        "import numba; from pdwctl.walker import cache_is_cold; "
        "print(cache_is_cold(), numba.config.CACHE_DIR)"
    )
    env = {**os.environ, "PDWCTL_CACHE_DIR": str(tmp_path)}
    said = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True)
    cold, cache = said.stdout.split()
    assert cold == "True" and Path(cache).is_relative_to(tmp_path)
    sub = Path(cache) / f"walker_{hashlib.sha1(b'pdwctl/walker').hexdigest()}"
    sub.mkdir(parents=True)
    (sub / "model.dynamics_into-1.py311.nbi").write_bytes(b"")
    said = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True)
    assert said.stdout.split()[0] == "False"


def test_a_failed_walks_record_ends_where_the_walk_did_at_any_rate():
    """A failure's state is the record's last sample: the distance a walk that fell went
    (its last sample's hip less its first) is the same at every record rate (it was short
    by up to one sample interval of travel, so a slower rate gave another distance)."""
    from conftest import experiment

    from pdwctl.walker.record import Expansion

    travels = set()
    for rate in (1000.0, 200.0, 37.0):
        walk = simulate(
            *_walker_args(experiment("paper-uneven", **{"simulation.record_rate": rate})), 15
        )
        assert walk.failure and walk.samples_t[-1] == walk.t_end
        travels.add(Expansion(walk).hip_travel())
    assert len(travels) == 1 and travels.pop() > 0.3
