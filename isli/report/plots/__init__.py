"""Figure drawing for `isli.report.figures`: one module per family of figures, plus shared plumbing.

common.py      saving, style, footers and the statistics the figures print (bootstrap CI, Wilson, ECE)
training.py    return curves and the grid-search table (train runs)
evaluation.py  generalization surface, confidence histograms, reliability, baseline comparison (eval runs)
episode.py     posterior timelines, disconnection, episode snapshots and GIF (recorded episodes)
"""
