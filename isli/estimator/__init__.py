"""The Bayesian estimator of the paper (policy.tex "Final leader identification task"): interaction features, the KDE likelihood, the
posterior, and the identification metrics, each written once.

Pipeline::

    episodes (R[k, i], visibility V[k, i], leader) --dataset_from_episodes--> InteractionDataset
    --fit_likelihood--> KDELikelihood (a tabulated log f_L - log f_F on a (time, feature) grid)
       (or --fit_conditional_logit--> the same table fitted to the true leader's posterior)
    --posterior / posterior_batch--> p(L_k = j | q_{0:k}) per step  --identify--> prediction, confidence
    --accuracy / brier_score / expected_calibration_error / time_to_identification (metrics)--> metrics

Shapes: E episodes, K steps, N agents (the prober is not an agent here).

Modules: features (x_i and the dataset), kde (the likelihood), logit (the evidence fitted to the posterior),
posterior (the recursion and identify), batch (ragged episodes), metrics.
"""
