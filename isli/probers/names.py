"""The names of every prober an evaluation can run, without importing any of them (the config checks
eval.probers against these before JAX is loaded). Each is a kind of isli.probers.policy.KINDS, or a
prober that watches another one's rollouts."""

PROBERS = ("learned", "random", "passive", "motion_classifier", "scripted_sweep", "motion_chaser", "oracle_pursuit",
           "oracle_station", "oracle_intercept", "learned_head")
ORACLES = ("oracle_pursuit", "oracle_station", "oracle_intercept")  # the probers told who leads: the oracle bound
WATCHES = {"motion_classifier": "passive"}  # a prober that rolls out another one's episodes (and never acts)
