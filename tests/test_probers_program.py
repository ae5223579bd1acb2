"""The one compiled rollout (isli/probers/program.py): its key streams and the options it refuses."""
from __future__ import annotations

import jax
import numpy as np
import pytest

from isli.env.params import EnvParams
from isli.probers.policy import scripted_policy
from isli.probers.program import KEY_STREAMS, compiled_rollout, episode_streams, one_stream


def test_an_episode_key_splits_into_four_streams_or_serves_all_four():
    key = jax.random.PRNGKey(3)
    split = [np.asarray(k) for k in episode_streams(key)]
    assert len({s.tobytes() for s in split}) == 4  # reset, hide, env steps, policy: independent
    assert all(np.array_equal(np.asarray(k), np.asarray(key)) for k in one_stream(key))
    assert KEY_STREAMS == {"independent": episode_streams, "one": one_stream}


@pytest.mark.parametrize("options, message", [
    ({"streams": "shared"}, "unknown key streams 'shared'; allowed: independent, one"),
    ({"num_steps": 0}, "num_steps must be >= 1, got 0"),
    ({"action_repeat": 0}, "action_repeat must be >= 1, got 0"),
])
def test_a_bad_rollout_option_is_refused_with_what_is_allowed(options, message):
    compiled_rollout.cache_clear()
    with pytest.raises(ValueError, match=message):
        compiled_rollout(scripted_policy("random", EnvParams()), **{"num_steps": 8, **options})
