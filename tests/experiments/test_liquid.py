import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from core.config import make_config
from core.errors import InvalidParameter
from core.experiments.liquid import (
    LiquidConfig,
    LiquidTask,
    knowledge_base_demos,
    plot_liquid,
    run_liquid,
    run_liquid_seeds,
    uniform_speedup_limit,
)
from core.sim.cup_arm import IIWA14_VELOCITY_LIMIT
from core.sim.slosh import simulate_slosh

SMALL = {"plant.path_steps": 1000, "costs.cost_steps": 50, "costs.settle_steps": 10}


def _config(**values) -> LiquidConfig:
    return make_config(LiquidConfig, {**SMALL, **values})


@pytest.fixture(scope="module")
def task() -> LiquidTask:
    return LiquidTask(_config())


def _random_thetas(task: LiquidTask, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return task.theta0[None] + 0.3 * rng.standard_normal((k, 1, task.config.policy.n_speed_basis))


def test_aldmp_path_stays_on_the_demonstration_whatever_the_speed_weights(task):
    tree = cKDTree(task.demo_y)
    assert tree.query(task.path)[0].max() < 3e-3  # the encoded path, [m]
    v = _random_thetas(task, 4, 0)[:, 0] / task.centers
    roll = task.dmp.rollout(0.01, speed_weights=v)
    for k in range(4):
        moving = roll.t <= roll.duration[k]
        assert tree.query(roll.position[k, moving])[0].max() < 3e-3


def test_cup_motion_integrates_to_the_path_and_times_like_the_aldmp(task):
    thetas = _random_thetas(task, 3, 1)
    motion = task.cup_motion(thetas)
    v = thetas[:, 0] / task.centers
    # against the AL-DMP's time integral on a fine grid (random thetas hit the speed floor,
    # where quadratures on the experiment's 1000 sigma steps differ by ~1e-3)
    exact = task.dmp.durations(v, path_steps=20_000)
    np.testing.assert_allclose(motion["duration"], exact, rtol=2e-3)
    # the velocity integrates (rectangle rule, dt) to the end of the path
    end = task.path[0] + motion["velocity"].sum(axis=1) * task.config.plant.dt
    np.testing.assert_allclose(end, np.broadcast_to(task.path[-1], end.shape), atol=5e-3)
    # the held accelerations reproduce the velocities, and the cup ends at rest
    np.testing.assert_allclose(
        np.cumsum(motion["accel"], axis=1) * task.config.plant.dt, motion["velocity"], atol=1e-9
    )
    assert np.all(motion["velocity"][:, -1] == 0.0)


def test_uniform_speed_up_divides_the_duration(task):
    t1 = task.simulate(task.theta0[None]).duration[0]
    t2 = task.simulate(task.theta0[None], 2.5).duration[0]
    assert t2 == pytest.approx(t1 / 2.5, rel=1e-9)


def test_the_demonstration_is_slow_and_dry_and_its_uniform_limit_is_tight(task):
    trials = task.simulate(task.theta0[None])
    assert not trials.spilled[0]
    assert trials.duration[0] == pytest.approx(task.config.policy.demo_duration, rel=0.05)
    limit = uniform_speedup_limit(task, tol=1e-2)
    scale = trials.duration[0] / limit
    assert not task.simulate(task.theta0[None], scale).spilled[0]
    assert task.simulate(task.theta0[None], scale * 1.03).spilled[0]


def test_dry_steps_cost_minus_u0_and_the_terminal_cost_is_xi_t_times_t(task):
    costs = task.costs(task.theta0[None])
    c = task.config
    np.testing.assert_allclose(costs[0, :-1], -c.cup.threshold)
    duration = task.simulate(task.theta0[None]).duration[0]
    assert costs[0, -1] == pytest.approx(c.costs.xi_t * duration)


def test_ilc_speeds_up_a_dry_trial_and_slows_down_a_wet_one():
    # the demonstration is slower than the default ILC floor, so check the sign with a low one
    task = LiquidTask(_config(**{"ilc.nu_min": 0.02}))
    c = task.config
    th = task.theta0
    n = c.costs.cost_steps + c.costs.settle_steps
    slosh = c.cup.slosh()
    ilc = c.ilc
    assert ilc.xi_nu * ilc.nu_max < ilc.xi_d * (slosh.u_max - c.cup.threshold)  # spill dominates
    x = task.step_phases[: c.costs.cost_steps]
    old = task.sigma_dot(th[None], x)[0]
    fast = task.sigma_dot(task.ilc_from_sensor(th, np.zeros(n))[None], x)[0]
    slow = task.sigma_dot(task.ilc_from_sensor(th, np.full(n, slosh.u_max))[None], x)[0]
    n_bins = c.costs.cost_steps
    middle = slice(n_bins // 10, -n_bins // 10)  # the fit is loose at the ends
    assert np.all(fast[middle] > old[middle])
    assert np.all(slow[middle] < old[middle])
    assert (
        task.simulate(task.ilc_from_sensor(th, np.zeros(n))[None]).duration[0]
        < task.simulate(th[None]).duration[0]
    )


def test_knowledge_base_has_five_profiles_of_other_paths(task):
    demos = knowledge_base_demos()
    assert len(demos) == len(task.knowledge_base) == 5
    for _t, y in demos:
        assert np.linalg.norm(y[0] - task.demo_y[0]) > 0.05
    durations = task.simulate(np.stack(task.knowledge_base)).duration
    np.testing.assert_allclose(durations, [d[0][-1] for d in demos], rtol=0.1)


def test_ik_carries_the_cup_along_the_aldmp_path(task):
    q, err = task.arm_path(40)
    assert err.max() < 1e-4
    assert q.shape == (40, 7)


def test_a_seeded_run_is_reproducible_and_reports_every_iteration(tmp_path):
    cfg = _config(trials=2, seed=3, profile_every=4, **{"learner.iterations": 8})
    seen = []
    a = run_liquid(cfg, lambda step, m: seen.append((step, m)))
    (b,), batcher = run_liquid_seeds(cfg, (3,))  # the trials in lockstep, batched
    assert batcher.rollouts == 2 * (9 + 2)  # initial + 8 learning, handed over + PI2 policy
    da, db = a.to_dict(), b.to_dict()
    for d in (da, db):
        d.pop("wall_s")
        d["summary"].pop("wall_s")
    assert da == db
    json.dumps(da)
    assert [s for s, _ in seen] == list(range(1, 17))
    keys = {"iteration", "trial", "cost_mean", "duration_s", "phase", "spilled"}
    assert all(keys <= set(m) for _, m in seen)
    assert [m["iteration"] for _, m in seen] == list(range(1, 9)) * 2
    assert [m["phase"] for _, m in seen[:5]] == [0.0] * 5  # the knowledge base first
    assert a.profiles.shape == (2, 3, a.profile_sigma.size)
    assert a.rollouts.tolist() == [10, 10]  # initial + 8 iterations + final evaluation
    # 5 knowledge-base and 3 ILC iterations: no trial switched to random exploration
    assert a.switch_iteration == (None, None) and da["switch_iteration"] == [None, None]
    assert da["summary"]["switch_iteration_mean"] is None
    assert da["summary"]["switched_trials"] == 0
    task = LiquidTask(cfg)
    again = task.simulate(a.final_theta)  # the reported policies are the ones evaluated
    np.testing.assert_array_equal(again.duration, a.final_duration)
    np.testing.assert_array_equal(again.spilled, a.final_spilled)
    paths = plot_liquid(a, tmp_path)
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)


def test_the_handover_is_the_cheapest_or_the_shortest_trial_the_sensor_called_dry():
    cfg = _config(trials=1, seed=5, handover="best_dry", **{"learner.iterations": 10})
    res = run_liquid(cfg)
    cost = res.cost[0]
    dry = ~res.spilled[0]
    assert dry.any() and not res.final_spilled[0]
    # the handed-over policy costs no more than any dry learning trial (the initial one too)
    assert res.final_cost[0] <= cost[dry].min() + 1e-9
    assert res.final_cost[0] <= res.initial_cost + 1e-9
    shortest = run_liquid(_config(trials=1, seed=5, **{"learner.iterations": 10}))
    assert shortest.config.handover == "shortest_dry"  # the default
    assert not shortest.final_spilled[0]
    assert shortest.final_duration[0] == shortest.best_dry_duration[0]
    assert shortest.policy_duration.shape == (1,)  # Algorithm 1's own policy, for the record
    with pytest.raises(InvalidParameter, match="handover"):
        LiquidConfig(handover="best")


def test_cancelling_keeps_whole_trials_only():
    cfg = _config(trials=3, **{"learner.iterations": 6})
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 9  # inside the second trial

    res = run_liquid(cfg, should_stop=stop)
    assert res.cancelled and res.cost.shape == (1, 6)


def test_bad_config_is_rejected():
    with pytest.raises(InvalidParameter, match="trials"):
        LiquidConfig(trials=0)
    with pytest.raises(InvalidParameter, match="fill_height"):
        make_config(LiquidConfig, {"cup.fill_height": 0.2})


def test_the_arm_executes_the_commanded_cup_path_at_the_demonstrations_speed(task):
    trials = task.simulate(task.theta0[None])
    assert trials.tracking_error[0] < 1e-3  # [m], torque-limited servos with feed-forward
    assert trials.max_tilt[0] < 1e-3  # [rad], the cup stays upright
    assert trials.velocity_ratio[0] < 1.0 and not trials.stopped[0]


def test_the_slosh_sees_the_executed_acceleration_not_the_commanded_one(task):
    # a start at speed: commanded, the cup's velocity jumps within one arm step; executed, the
    # torque limits spread the jump, so the accelerometer's peak is far below the reference's
    theta = task.theta0.copy()
    theta[0, 0] += 1.0  # x = 1 at sigma = 0: the first basis function shapes the start
    a = task.arm_reference(theta[None])
    h = task.config.plant.dt / task.config.plant.arm_substeps
    vel = np.diff(a["cup"][0], axis=0) / h
    commanded = np.linalg.norm(np.diff(vel, axis=0), axis=1).max() / h  # [m/s^2]
    assert np.linalg.norm(vel[5]) > 0.3  # it does start at speed
    run = task.arm.execute(a["q"], a["qd"], a["tau_ff"], task.joints[0])
    executed = np.linalg.norm(run.specific_force[0] - run.specific_force[0, :1], axis=1).max()
    assert executed < 0.5 * commanded
    # the executed cup lags behind the commanded one at the start
    trials = task.simulate(theta[None])
    assert trials.tracking_error[0] > 1e-3  # the lag at the start


def test_over_the_joint_velocity_limit_the_arm_stops_and_the_trial_fails(task):
    fast = task.simulate(task.theta0[None], 6.0)
    assert fast.stopped[0] and fast.spilled[0]
    assert fast.velocity_ratio[0] > 1.0
    assert fast.velocity_ratio[0] < 1.05  # the stop comes at the first excess
    slow = task.simulate(task.theta0[None], 2.0)
    assert not slow.stopped[0] and slow.velocity_ratio[0] < 1.0


def test_a_batch_of_rollouts_equals_the_rollouts_one_by_one(task):
    # four horizons (3-7 s), a safety stop and a random profile in one batch: each is read
    # over its own horizon, so the batch pads nothing into a rollout's figures; the batch's
    # MuJoCo chunks end at all four horizons, a rollout alone's at its own only, so this also
    # checks that a rollout continued from a chunk's end state is the rollout unchunked
    t_sigma, rate = (np.concatenate(a) for a in zip(*(
        task.timing(th, scale) for th, scale in (
            (task.theta0[None], 2.0), (task.theta0[None], 6.0), (task.theta0[None], 3.5),
            (_random_thetas(task, 1, 7), 1.5))), strict=True))
    batch = task.plant.simulate(t_sigma, rate)
    assert batch.stopped[1] and not batch.stopped[0]
    assert len(set(task.plant.horizon(batch.duration).tolist())) == 4
    singles = [task.plant.simulate(t_sigma[i:i + 1], rate[i:i + 1]) for i in range(4)]
    for name in ("duration", "step_voltage", "max_voltage", "max_wall", "spilled", "row_steps",
                 "velocity_ratio", "torque_ratio", "tracking_error", "max_tilt", "stopped"):
        np.testing.assert_array_equal(getattr(batch, name),
                                      np.concatenate([getattr(s, name) for s in singles]), name)


def test_the_chunked_arm_equals_one_rollout_of_the_whole_reference(task):
    # the reference computed at once and run as one mujoco.rollout (CupArm.execute), read
    # over the horizon here, against the plant's chunked execution and slosh
    noise = np.random.default_rng(3).standard_normal(task.theta0.shape)
    thetas = np.stack([task.theta0, task.theta0 + 0.05 * noise])
    scale = 2.2
    trials = task.simulate(thetas, scale)
    ref = task.arm_reference(thetas, scale)
    run = task.arm.execute(ref["q"], ref["qd"], ref["tau_ff"], task.joints[0])
    c = task.config.plant
    horizon = task.plant.horizon(ref["duration"])
    assert not trials.stopped.any() and len(set(horizon.tolist())) == 2
    for k, n in enumerate(horizon * c.arm_substeps):
        assert trials.velocity_ratio[k] == np.max(np.abs(run.qd[k, :n]) / IIWA14_VELOCITY_LIMIT)
        assert trials.max_tilt[k] == run.tilt[k, :n].max()
        force = run.specific_force[k, :n].reshape(-1, c.arm_substeps, 3).mean(axis=1)
        force[:, 2] -= task.config.cup.slosh().gravity
        trace = simulate_slosh(force[None], c.dt, task.config.cup.slosh())
        assert trials.max_wall[k] == trace.wall[0, 1:].max() > 0.0
        assert trials.max_voltage[k] == trace.voltage[0, 1:].max()


def _plain_reference(plant, t_sigma, rate):
    """The commanded motion from the formulas, one rollout and one column at a time: sigma(tau)
    by inverting t(sigma), s' = sigma_dot there while moving, s'' its backward difference,
    q(sigma), dq/dsigma, A, B, D, G and the path interpolated in sigma by np.interp."""
    c = plant.config.plant
    h = c.dt / c.arm_substeps
    n = int(np.ceil((t_sigma[:, -1].max() + c.settle) / c.dt)) + 1
    tau = (np.arange(n * c.arm_substeps) + 1) * h - c.dt
    d = plant.dynamics
    out = {k: [] for k in ("q", "qd", "tau_ff", "cup", "gravity")}
    for ts, r in zip(t_sigma, rate, strict=True):
        sig = np.interp(tau, ts, plant.sigma)
        sd = np.where((tau >= 0) & (tau <= ts[-1]), np.interp(sig, plant.sigma, r), 0.0)
        sdd = np.diff(sd, prepend=0.0) / h

        def col(a, sig=sig):
            return np.stack([np.interp(sig, plant.sigma, a[:, i]) for i in range(a.shape[1])], -1)

        g = col(d.g)
        out["q"].append(col(plant.joints))
        out["qd"].append(col(plant.joints_ds) * sd[:, None])
        out["tau_ff"].append(col(d.a) * sdd[:, None] + col(d.b) * sd[:, None] ** 2
                             + col(d.d) * sd[:, None] + g)
        out["cup"].append(col(plant.path))
        out["gravity"].append(g)
    return {k: np.array(v) for k, v in out.items()}


def test_the_reference_spans_equal_the_reference_written_plainly(task):
    # CupPlant.reference_span interpolates all columns on shared weights, span by span; the
    # plain formulas above (np.interp per rollout and column, the whole motion at once) must
    # give the same commanded motion to rounding, on every span the chunks may cut
    t_sigma, rate = (np.concatenate(a) for a in zip(*(
        task.timing(th, scale) for th, scale in ((task.theta0[None], 2.5),
                                                 (_random_thetas(task, 2, 11), 1.7))),
        strict=True))
    plain = _plain_reference(task.plant, t_sigma, rate)
    total = plain["q"].shape[1]
    for a, b in ((0, total), (0, 7), (1, 1000), (997, 2503), (total - 5, total)):
        span = task.plant.reference_span(t_sigma, rate, a, b)
        for k, v in plain.items():
            scale = np.abs(v).max()
            np.testing.assert_allclose(span[k], v[:, a:b], rtol=0, atol=1e-12 * scale,
                                       err_msg=f"{k} over steps {a}-{b}")
