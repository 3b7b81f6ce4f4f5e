"""The predict() contract every policy shares (agents/policies/base.py): state per row, resets on episode starts,
a functional state, float copies of integer states, the zero policy and the helpers."""
from __future__ import annotations

import numpy as np
import pytest

from agents.policies.base import Policy
from agents.policies.zero import ZeroPolicy
from geosk_env.observe import OBS_DIM, OBS_PROPELLANT

class _Counter(Policy):
    """A stateful test policy: the state counts calls (+0.5 each); the action echoes it on the radial axis."""

    def initial_state(self, n):
        return np.zeros((n, 1), dtype=int)  # an integer initial state: predict must still work in float

    def _act(self, obs, state):
        state = state + 0.5
        return np.column_stack([state[:, 0], np.zeros(len(obs)), np.zeros(len(obs))]), state


def test_predict_keeps_state_per_row_and_resets_on_episode_start():
    p = _Counter()
    obs = np.zeros((3, OBS_DIM))
    a, st = p.predict(obs)
    assert st.dtype == float and st[:, 0].tolist() == [0.5, 0.5, 0.5]
    a, st = p.predict(obs, episode_start=np.array([False, True, False]))
    assert st[:, 0].tolist() == [1.0, 0.5, 1.0] and a[:, 0].tolist() == [1.0, 0.5, 1.0]
    # integer flags are flags per row (not row indices): only row 0 restarts
    a, st = p.predict(obs, episode_start=[1, 0, 0])
    assert st[:, 0].tolist() == [0.5, 1.0, 1.5]
    # a scalar flag applies to every row
    a, st = p.predict(obs, episode_start=True)
    assert st[:, 0].tolist() == [0.5, 0.5, 0.5]


def test_predict_functional_state_replaces_the_internal_one():
    p = _Counter()
    obs = np.zeros((2, OBS_DIM))
    p.predict(obs)
    given_state = [[10], [20]]  # a list of ints: converted to float, not used in place
    a, st = p.predict(obs, state=given_state)
    assert st[:, 0].tolist() == [10.5, 20.5] and given_state == [[10], [20]]
    # one observation with a 1-D state
    a, st = p.predict(np.zeros(OBS_DIM), state=np.array([3.0]))
    assert a.shape == (3,) and a.dtype == np.float32 and st.tolist() == [3.5]
    # a batch-size change restarts the state
    a, st = p.predict(np.zeros((4, OBS_DIM)))
    assert st[:, 0].tolist() == [0.5] * 4


def test_memoryless_policy_state_and_zero_policy_shapes():
    p = ZeroPolicy()
    a, st = p.predict(np.zeros((5, OBS_DIM)))
    assert a.shape == (5, 3) and not a.any() and st.shape == (5, 0)
    a, st = p.predict(np.zeros(OBS_DIM))
    assert a.shape == (3,) and st.shape == (0,)


def test_policy_helpers_mass_scaling_and_clipping():
    p = ZeroPolicy()
    obs = np.zeros((2, OBS_DIM))
    obs[:, OBS_PROPELLANT] = [0.0, 10.0]  # % of the initial mass used
    assert p.mass_kg(obs).tolist() == pytest.approx([p.mass0_kg, 0.9 * p.mass0_kg])
    obs[:, 3:6] = [[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]
    assert p.relative_state(obs)[0, 3:].tolist() == [1.0, 2.0, 3.0]  # obs × VEL_SCALE_MPS (1 m/s) = m/s
    acc = np.array([[3.0, 4.0, 0.0], [0.3, 0.4, 0.0]]) * p.thrust_n / p.mass0_kg
    a = p.accel_to_action(acc, np.full(2, p.mass0_kg))
    assert a[0].tolist() == pytest.approx([0.6, 0.8, 0.0]) and a[1].tolist() == pytest.approx([0.3, 0.4, 0.0])


class _InPlace(Policy):
    """Updates an integer-initialised, two-column state in place (predict must hand it a float copy)."""

    def initial_state(self, n):
        return np.zeros((n, 2), dtype=int)

    def _act(self, obs, state):
        state += 0.5
        return np.zeros((len(obs), 3)), state


def test_predict_state_is_float_for_in_place_updates_and_2d_flags():
    p = _InPlace()
    _, st = p.predict(np.zeros((2, OBS_DIM)))
    assert st.tolist() == [[0.5, 0.5], [0.5, 0.5]]
    _, st = p.predict(np.zeros((2, OBS_DIM)), episode_start=np.array([[True], [False]]))  # (N, 1) flags
    assert st.tolist() == [[0.5, 0.5], [1.0, 1.0]]
    _, st = p.predict(np.zeros(OBS_DIM), state=np.array([1.0, 2.0]))  # one observation, a 2-element state
    assert st.tolist() == [1.5, 2.5]
