# Copyright 2026 The rangeguide_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The batch form of kalman_turn against the scalar filter, run by run, bit for bit."""

import math

import numpy as np
import pytest
from rangeguide_ros.core.estimation.scalar import FiniteDifference
from rangeguide_ros.core.estimation.turning import TurnAwareKalman
from rangeguide_ros.core.estimation.turning_batch import batch_refusal, BatchTurnKalman
from rangeguide_ros.core.guidance.law import sliding_variable, turn_rate_command

RATE, SECONDS = 20.0, 60.0


def _readings(rng, n, steps):
    """Ranges of a pursuer circling at ~2 m, noise, spikes of 1-3 readings, plateaus."""
    t = np.arange(steps) / RATE
    base = 2.0 + rng.uniform(0, 8, n)[:, None] * np.exp(-t / rng.uniform(10, 40, n)[:, None])
    wobble = 0.1 * np.sin(2 * math.pi * t / rng.uniform(5, 30, n)[:, None]
                          + rng.uniform(0, 6, n)[:, None])
    noise = rng.uniform(0.01, 0.08, n)[:, None] * rng.standard_normal((n, steps))
    z = base + wobble + noise
    for i in range(n):                 # spikes of 1, 2 or 3 readings (up or down)
        for _ in range(int(rng.integers(0, 6))):
            k, width = int(rng.integers(5, steps - 5)), int(rng.choice([1, 1, 1, 2, 2, 3]))
            z[i, k:k + width] += rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 1.2)
        if rng.random() < 0.5:         # a plateau (a burst), some beyond bias_timeout
            k, width = int(rng.integers(5, steps // 2)), int(rng.uniform(1.0, 9.0) * RATE)
            z[i, k:k + width] += rng.uniform(0.2, 0.9)
    return t, z, noise.std(axis=1)


def _update_both(batch, scalar, t, z, take):
    """Give the readings z at t to the runs in ``take``, both forms; assert them equal."""
    batch.update(t, z, take)
    for f, value, taken in zip(scalar, z, take):
        if taken:
            f.update(t, float(value))
    live = ~batch.off
    assert np.array_equal(batch.x[live], np.array([f._x for f in scalar])[live]), t
    assert np.array_equal(batch.p[live], np.array([f._p for f in scalar])[live]), t
    assert np.array_equal(batch.r[live], np.array([f.r for f in scalar])[live]), t


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_the_batch_filter_is_the_scalar_filter_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    n, steps = 60, int(SECONDS * RATE)
    t, z, std = _readings(rng, n, steps)
    told = std * rng.choice([0.55, 1.0, 1.0, 2.0], n)     # some told too little
    scalar = [TurnAwareKalman(measurement_std=s, max_range_rate=0.65) for s in told]
    batch = BatchTurnKalman([TurnAwareKalman(measurement_std=s, max_range_rate=0.65)
                             for s in told])
    d0, gamma, delta = 2.0, rng.uniform(0.2, 1.0, n), rng.uniform(0.2, 0.9, n)
    replayed, timed_out = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    u = np.zeros(n)
    skip = rng.random((steps, n)) < 0.03     # readings a run does not take (a gate's)
    skip[0] = False
    skipped = np.zeros(n, dtype=bool)
    for k in range(steps):
        if k:
            expected = [f.predict_reading(t[k]) for f in scalar]
            live = ~batch.off
            assert np.array_equal(batch.predict_reading(t[k])[live],
                                  np.array(expected)[live]), k
        breaking, bursting = batch.run > 0, batch.burst.copy()
        take = ~skip[k]
        _update_both(batch, scalar, float(t[k]), z[:, k], take)
        skipped |= skip[k] & ~batch.off
        replayed |= take & breaking & (batch.run == 0) & ~batch.off
        timed_out |= take & bursting & ~batch.burst & ~breaking     # ended by bias_timeout
        d_hat, rate = batch.estimate()
        u = np.where(take, turn_rate_command(sliding_variable(d_hat, rate, d0, gamma, delta),
                                             1.0), u)        # a skipped reading: held
        for f, ui, taken in zip(scalar, u, take):
            if taken:
                f.set_ego(float(t[k]), 0.5, float(ui))
        batch.command(0.5, u)
    # every path taken: readings held and replayed, steps of three readings taken as
    # bursts and as the range's (rescues), noise widened, readings skipped (each run its
    # own times and noise windows then); a run on the path never did
    # what the batch does not do (a restart, a reading refused)
    widened = batch.r > batch.told
    rescued = np.array([f.rescues > 0 for f in scalar])
    bursts = np.array([f.bursts > 0 for f in scalar])
    on = ~batch.off
    assert replayed[on].any() and widened[on].any() and rescued[on].any() and bursts[on].any()
    assert timed_out[on].any() and skipped[on].all()
    for i, f in enumerate(scalar):
        if not batch.off[i]:
            assert (f.restarts, f.rejected) == (0, 0), i
    assert batch.off.sum() <= n // 4, batch.off.sum()      # most followed to the end


def test_a_burst_that_ends_slowly_is_held_many_readings_and_followed():
    # a burst whose bias shrinks to 1.5 sigma before it ends: the end's log-likelihood
    # ratio grows slowly to END_LLR, up to a dozen readings held (the batch held 6 and
    # left the path: 7 of 200 NLOS runs on the lagged plant)
    rng = np.random.default_rng(6)
    n, steps = 60, int(20.0 * RATE)
    t = np.arange(steps) / RATE
    z = 4.0 + 0.08 * rng.standard_normal((n, steps))
    bias = np.concatenate([np.full(20, 0.3), np.linspace(0.3, 0.12, 40), np.full(20, 0.12)])
    for i in range(n):
        k = int(rng.integers(60, 200))
        z[i, k:k + bias.size] += bias
    scalar = [TurnAwareKalman(measurement_std=0.08, max_range_rate=0.65) for _ in range(n)]
    batch = BatchTurnKalman([TurnAwareKalman(measurement_std=0.08, max_range_rate=0.65)
                             for _ in range(n)])
    longest = np.zeros(n, dtype=int)
    take = np.ones(n, dtype=bool)
    for k in range(steps):
        if k:
            live = ~batch.off
            assert np.array_equal(batch.predict_reading(t[k])[live],
                                  np.array([f.predict_reading(t[k]) for f in scalar])[live])
        _update_both(batch, scalar, float(t[k]), z[:, k], take)
        longest = np.maximum(longest, np.where(batch.off, 0, batch.run))
        for f in scalar:
            f.set_ego(float(t[k]), 0.0, 0.0)
        batch.command(0.0, np.zeros(n))
    on = ~batch.off
    assert on.sum() >= 0.9 * n and (longest[on] > 6).sum() >= 2, (on.sum(), longest)


def test_filters_the_batch_cannot_take_are_named():
    assert batch_refusal([TurnAwareKalman(), TurnAwareKalman()]) == ''
    assert 'other than kalman_turn' in batch_refusal([TurnAwareKalman(), FiniteDifference()])
    assert 'settings differ' in batch_refusal([TurnAwareKalman(),
                                               TurnAwareKalman(accel_noise=0.01)])
    assert 'burst_detection' in batch_refusal([TurnAwareKalman(burst_detection=False)])
    assert batch_refusal([TurnAwareKalman(turn_lag=0.1)]) == ''
    assert 'settings differ' in batch_refusal([TurnAwareKalman(turn_lag=0.1),
                                               TurnAwareKalman(turn_lag=0.2)])
    with pytest.raises(ValueError, match='burst_detection'):
        BatchTurnKalman([TurnAwareKalman(burst_detection=False)])


@pytest.mark.parametrize('seed, lag, odometry', [(3, 0.1, True), (4, 0.2, True),
                                                 (5, 0.1, False)])
def test_a_lagging_turn_is_the_scalar_filters_bit_for_bit(seed, lag, odometry):
    # a base whose turn lags: commands one lag ahead of each reading, odometry at 50 Hz
    # (its speed and turn rate the input, some samples at a reading's own time), readings
    # skipped by some runs (their commands missing from their schedules): every state,
    # covariance, prediction and decision equal to the scalar filters', at every reading
    rng = np.random.default_rng(seed)
    n, steps = 40, int(30.0 * RATE)
    t, z, std = _readings(rng, n, steps)
    told = std * rng.choice([0.55, 1.0, 2.0], n)
    scalar = [TurnAwareKalman(measurement_std=s, max_range_rate=0.65, turn_lag=lag)
              for s in told]
    batch = BatchTurnKalman([TurnAwareKalman(measurement_std=s, max_range_rate=0.65,
                                             turn_lag=lag) for s in told])
    d0, gamma, delta = 2.0, rng.uniform(0.2, 1.0, n), rng.uniform(0.2, 0.9, n)
    skip = rng.random((steps, n)) < 0.04
    skip[0] = False
    odo = np.arange(int(30.0 * 50.0) + 2) / 50.0       # the odometry's own clock
    turn = np.zeros(n)                                  # the base's turn rate (a lag)
    if odometry:
        for f in scalar:
            f.set_odometry(0.0, 0.0, 0.0, 0.0, 0.5, 0.0)
        batch.odometry(0.0, np.full(n, 0.5), np.zeros(n))
    u, split = np.zeros(n), 0
    for k in range(steps):
        live = ~batch.off
        if k:
            expected = np.array([f.predict_reading(t[k]) for f in scalar])
            assert np.array_equal(batch.predict_reading(t[k])[live], expected[live]), k
        take = ~skip[k]
        split = max(split, len(batch.input.groups(np.arange(n), t[k])))
        _update_both(batch, scalar, float(t[k]), z[:, k], take)
        live = ~batch.off
        ahead = float(t[k]) + lag
        d_hat, rate = batch.predict(ahead)
        expected = np.array([tuple(f.predict(ahead)) for f in scalar])
        assert np.array_equal(d_hat[live & take], expected[live & take, 0]), k
        assert np.array_equal(rate[live & take], expected[live & take, 1]), k
        u = np.where(take, turn_rate_command(sliding_variable(d_hat, rate, d0, gamma, delta),
                                             1.0), u)
        for f, ui, taken in zip(scalar, u, take):
            if taken:
                f.set_ego(ahead, 0.5, float(ui))
        batch.command_at(ahead, 0.5, u, np.flatnonzero(take), odometry)
        if odometry and k + 1 < steps:
            for to in odo[(odo > t[k]) & (odo <= t[k + 1])].tolist():
                turn = turn + (u - turn) * (1.0 - math.exp(-0.02 / lag))
                v = 0.5 * 1.03 + 0.005 * rng.standard_normal(n)
                w = turn + 0.01 + 0.01 * rng.standard_normal(n)
                for f, vi, wi in zip(scalar, v, w):
                    f.set_odometry(to, 0.0, 0.0, 0.0, float(vi), float(wi))
                batch.odometry(to, v, w)
    on = ~batch.off
    assert on.sum() >= n // 2, on.sum()
    assert split > 1            # runs that skipped a reading went their own way
    assert np.array([f.bursts > 0 for f in scalar])[on].any()
