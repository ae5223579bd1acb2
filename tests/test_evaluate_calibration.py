"""The calibration fits of an evaluation (isli.evaluate.calibration) on synthetic rollouts."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from isli.evaluate.calibration import FitGrid, fit_likelihoods
from isli.evaluate.schema import EstimatorConfig

N, K, E = 5, 40, 16


def _rollouts(kind, setting, n, vs, episodes, split, action_repeat, hide=False, observed=None):
    """One seed, one speed: the leader (agent e % N) takes half of the interactions, each follower an eighth."""
    leaders = np.arange(episodes) % n
    share = np.full((episodes, K, n), 0.5 / (n - 1))
    share[np.arange(episodes), :, leaders] = 0.5
    ro = SimpleNamespace(length=np.full((1, 1, episodes), K), proportions=share[None, None],
                         counts=np.zeros((1, 1, episodes, K, n)), visible=np.ones((1, 1, episodes, K, n), bool),
                         leader=leaders[None, None], v_max=np.asarray(vs), episode=np.arange(episodes))
    return ro, None, None, None


def test_a_fitted_temperature_is_written_into_the_records_notes(tmp_path):
    est = EstimatorConfig(fit_temperature=True, fit_episodes=E, step_stride=1)
    grid = FitGrid(fit_ns=(N,), fit_vs=(0.3,), ns=(N,), vs=(0.3,), max_steps=K, dt=0.05)
    logged = []
    fits, notes = fit_likelihoods(_rollouts, est, grid, "learned", "isli", 1, num_seeds=1, seed_label=lambda s: 7,
                                  save_dir=tmp_path, log=logged.append)
    (_lik, temperature, how), = fits
    assert how == "kde" and np.isfinite(temperature) and temperature > 0
    assert notes == [f"learned/isli/seed 7: evidence temperature {temperature:.4g}, fitted (snapshot) on {E // 2} "
                     "calibration episodes"]
    assert any(notes[0] in line for line in logged)
    assert (tmp_path / "likelihood-learned-isli-ar1-seed7.npz").is_file()


def test_the_conditional_logit_evidence_is_fitted_when_asked_and_names_its_smoothness(tmp_path):
    from isli.estimator.logit import PENALTIES
    from isli.estimator.names import EVIDENCE_FITS
    from isli.evaluate.calibration import EVIDENCE_FITTERS

    assert tuple(EVIDENCE_FITTERS) == EVIDENCE_FITS  # every name the config check allows has its fit
    from isli.estimator.posterior import posterior

    est = EstimatorConfig(evidence="conditional_logit", fit_episodes=E, step_stride=4, time_bins=4, grid_size=8)
    grid = FitGrid(fit_ns=(N,), fit_vs=(0.3,), ns=(N,), vs=(0.3,), max_steps=K, dt=0.05)
    fits, notes = fit_likelihoods(_rollouts, est, grid, "learned", "isli", 1, num_seeds=1, seed_label=lambda s: 0,
                                  save_dir=tmp_path, log=lambda line: None)
    (lik, temperature, how), = fits
    assert how == "kde" and temperature == 1.0  # "kde": fitted, not the flat fallback
    assert len(notes) == 1 and notes[0].startswith("learned/isli/seed 0: conditional logit, smoothness ")
    assert float(notes[0].split("smoothness ")[1].split()[0]) in PENALTIES
    share = np.full((K, N), 0.5 / (N - 1))
    share[:, 2] = 0.5  # the calibration episodes' pattern: agent 2 leads, and the fitted posterior says so
    assert posterior(lik, share, mode="snapshot")[-1].argmax() == 2


def test_a_fit_per_swarm_size_plays_its_calibration_episodes_at_that_size_alone(tmp_path):
    asked = []

    def rollouts(kind, setting, n, *args, **kwargs):
        asked.append(n)
        return _rollouts(kind, setting, n, *args, **kwargs)

    est = EstimatorConfig(evidence="conditional_logit", fit_per_num_agents=True, fit_episodes=E, step_stride=4,
                          time_bins=4, grid_size=8)
    grid = FitGrid(fit_ns=(3, 7), fit_vs=(0.3,), ns=(N, 7), vs=(0.3,), max_steps=K, dt=0.05)
    fits, notes = fit_likelihoods(rollouts, est, grid, "learned", "isli", 1, num_seeds=1, seed_label=lambda s: 4,
                                  save_dir=tmp_path, log=lambda line: None, at_num_agents=N)
    assert asked == [N]  # neither of grid.fit_ns: the tested size alone
    assert len(notes) == 1 and notes[0].startswith(f"learned/isli/N = {N}/seed 4: conditional logit, smoothness ")
    assert [p.name for p in tmp_path.iterdir()] == [f"likelihood-learned-isli-ar1-n{N}-seed4.npz"]
    asked.clear()
    fit_likelihoods(rollouts, est, grid, "learned", "isli", 1, num_seeds=1, seed_label=lambda s: 4,
                    save_dir=tmp_path, log=lambda line: None)
    assert asked == [3, 7]  # without at_num_agents: the pooled sizes, as before
