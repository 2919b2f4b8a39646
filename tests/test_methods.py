"""The four method stacks built as Gymnasium wrappers (`make_env`) and the batched
evaluation (`evaluate`, through `MethodBatch`) are one definition of each method: with the
same non-zero policy on the same path they drive the same episode, step by step."""

import numpy as np
import pytest

from revo_lite import evaluate, evaluation_paths, make_env
from revo_lite.env import METHODS


def wobbly_policy(obs: np.ndarray) -> np.ndarray:
    """A deterministic, non-zero policy obs (B, d) -> (B, 1) that uses the whole observation
    (REVO+F's last entry, tau_VOD, included)."""
    obs = np.asarray(obs, np.float64)
    return (0.6 * np.sin(7.0 * obs.sum(axis=-1, keepdims=True)) + 0.1).astype(np.float32)


@pytest.mark.parametrize("method", METHODS)
def test_the_wrapper_stack_and_the_batched_evaluation_drive_the_same_episode(method):
    path = evaluation_paths(1, seed=3)[0]
    policy = None if method == "vod" else wobbly_policy
    res = evaluate(policy, method, [path], record=True)

    env = make_env(method)
    obs, info = env.reset(seed=0, options={"path": path})
    speeds, distances = [info["speed"]], [info["distance"]]
    done = False
    while not done:
        if method == "vod":
            action = np.array([info["tau_vod"]])  # float64, as VODPolicy gives it
        else:
            action = wobbly_policy(obs[None])[0]
        obs, _, terminated, truncated, info = env.step(action)
        speeds.append(info["speed"])
        distances.append(info["distance"])
        done = terminated or truncated

    n = int(res["steps"][0]) + 1
    assert len(speeds) == n, (len(speeds), n)
    # The record marks the step that ended an episode early (failure, path end) with NaN.
    last = n if np.isfinite(res["speed_trace"][0][n - 1]) else n - 1
    np.testing.assert_array_equal(res["speed_trace"][0][:last], speeds[:last])
    np.testing.assert_array_equal(res["s_trace"][0][:last], distances[:last])
    np.testing.assert_array_equal(res["distance"][0], distances[-1])
    assert res["failure"][0] == info.get("failure", "")
