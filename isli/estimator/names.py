"""The names an estimator config may hold, without importing the estimator (NumPy, pandas, SciPy): the evaluation's
config checks eval.estimator against these before any of them load."""

FEATURES = ("scaled", "raw")  # isli.estimator.features.interaction_feature
TIME_SCALES = ("sqrt", "linear")  # isli.estimator.features.step_time
EVIDENCE_FITS = ("kde", "conditional_logit")  # isli.estimator.kde.fit_likelihood, isli.estimator.logit
MODES = ("recursive", "snapshot")  # isli.estimator.posterior.posterior
MODE_SUMMARIES = {"snapshot": "Bayes' rule on the cumulative counts",
                  "recursive": "the paper's recursion, which counts the history again at every step"}
"""What each posterior mode is, in the words a figure prints beside its name."""
