"""The names an estimator config may hold, without importing the estimator (NumPy, pandas, SciPy): the evaluation's
config checks eval.estimator against these before any of them load."""

FEATURES = ("scaled", "raw")  # isli.estimator.features.interaction_feature
TIME_SCALES = ("sqrt", "linear")  # isli.estimator.features.step_time
MODES = ("recursive", "snapshot")  # isli.estimator.posterior.posterior
