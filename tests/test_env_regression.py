"""What the task envs show a policy and pay it does not change with a restructuring of their code: fixed-seed CPU
rollouts against the values recorded in ``tests/data/env_regression.npz`` (``tests/regression_rollouts.py``)."""

import numpy as np
import pytest
from regression_rollouts import RECORD, rollouts


@pytest.fixture(scope="module")
def recorded():
    return dict(np.load(RECORD))


@pytest.fixture(scope="module")
def current():
    return rollouts()


@pytest.mark.parametrize("key", ["grasp_start_policy", "grasp_policy", "grasp_critic", "grasp_reward", "grasp_terms",
                                 "grasp_done", "grasp_body_q", "imitation_policy", "imitation_reward", "imitation_done",
                                 "imitation_body_q"])
def test_rollout_matches_the_record(recorded, current, key):
    a, b = recorded[key], current[key]
    assert a.shape == b.shape, (key, a.shape, b.shape)
    if a.dtype == bool:
        assert np.array_equal(a, b), key
    else:
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-5, err_msg=key)
