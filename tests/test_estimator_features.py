"""isli.estimator.features: the interaction feature and the dataset the likelihood is fitted on."""
import numpy as np
import pytest

from estimator_fixtures import synth
from isli.estimator import features


def test_feature_scaled_raw_and_edge_cases():
    R = np.array([[0.0, 0.0, 0.0], [0.5, 0.25, 0.25], [0.5, 0.25, 0.25]])
    mask = np.array([[1, 1, 1], [1, 1, 1], [0, 1, 1]], bool)
    x = features.interaction_feature(R, mask, feature="scaled")
    # no interaction yet: everybody average; hidden agent: 0; renormalised over the visible
    np.testing.assert_allclose(x, [[1, 1, 1], [1.5, 0.75, 0.75], [0, 1, 1]])
    raw = features.interaction_feature(R, mask, feature="raw")
    np.testing.assert_allclose(raw, [[1 / 3] * 3, [0.5, 0.25, 0.25], [0, 0.5, 0.5]])
    # counts give the same feature as shares
    np.testing.assert_allclose(features.interaction_feature(R * 40, mask, feature="scaled"), x)
    with pytest.raises(TypeError, match="feature"):  # no default of its own: eval.estimator.feature chooses
        features.interaction_feature(R, mask)


def test_dataset_mixed_sizes_masks_and_padding():
    rng = np.random.default_rng(3)
    R5, _ = synth(rng, 1, 20, 5, 2.0)
    R7, _ = synth(rng, 1, 30, 7, 2.0)
    m7 = np.ones((30, 7), bool)
    m7[10:, 6] = False  # agent 6 disconnects at step 10
    ds = features.dataset_from_episodes([R5[0], R7[0]], [4, 2], masks=[np.ones((20, 5), bool), m7],
                                   feature="scaled", time_scale="linear")
    assert len(ds) == 20 * 5 + 30 * 7 - 20
    assert ds.horizon == 30 and ds.feature_name == "scaled"
    assert ds.is_leader.sum() == 20 + 30
    assert np.all(ds.step[ds.is_leader & (ds.episode == 0)] == np.arange(20))
    np.testing.assert_allclose(ds.time, ds.step / 29)
    assert set(ds.num_visible[(ds.episode == 1) & (ds.step >= 10)]) == {6}
    # scaled feature averages to 1 over the visible agents at every (episode, step)
    df = ds.to_frame()
    np.testing.assert_allclose(df.groupby(["episode", "step"])["feature"].mean(), 1.0)
    # padding: the 5-agent episode padded to 7 with num_agents gives the same rows
    pad = np.zeros((20, 7))
    pad[:, :5] = R5[0]
    dsp = features.dataset_from_episodes(pad[None], [4], num_agents=[5], horizon=30, feature="scaled")
    ds0 = df[df.episode == 0]
    np.testing.assert_allclose(dsp.feature, ds0.feature)
    np.testing.assert_array_equal(dsp.is_leader, ds0.is_leader)
    # stride keeps every other step
    assert len(features.dataset_from_episodes(R5, [0], step_stride=2, feature="raw")) == 10 * 5
    # defaults: the raw share (sums to 1 over the visible once there is an interaction), sqrt time
    dr = features.dataset_from_episodes([R7[0]], [2], masks=[m7], feature="raw").to_frame()
    assert features.dataset_from_episodes([R7[0]], [2], feature="raw").feature_name == "raw"
    sums = dr.groupby("step")["feature"].sum()
    np.testing.assert_allclose(sums[R7[0].sum(-1) > 0], 1.0)
    np.testing.assert_allclose(dr.time, np.sqrt(dr.step / 29))


@pytest.mark.parametrize("call, match", [
    (lambda: features.dataset_from_episodes([], [], feature="raw"), "no episodes"),
    (lambda: features.dataset_from_episodes(np.zeros((2, 5, 3)), [0], feature="raw"), "leaders has 1"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [3], feature="raw"), r"leaders\[0\] = 3"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], masks=np.ones((1, 5, 2)), feature="raw"), "masks"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 0, 3)), [0], feature="raw"), "K = 0"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], masks=np.zeros((1, 5, 3)), feature="raw"), "empty"),
    (lambda: features.dataset_from_episodes(np.full((1, 5, 3), np.nan), [0], feature="raw"), "finite"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], feature="log"), "'log'"),
    (lambda: features.dataset_from_episodes(np.zeros((1, 5, 3)), [0], time_scale="log", feature="raw"), "'log'"),
])
def test_bad_feature_inputs_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()
