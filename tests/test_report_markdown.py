"""The numbers table in a reader's units: a value it does not have reads as a dash, never as `nan`."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from isli.report.markdown import numbers_markdown


def test_a_missing_number_reads_as_a_dash_and_the_others_keep_their_digits():
    one_seed = pd.DataFrame({"arch": ["gat_ds_rn", "tgr"], "final_return_sd": [math.nan, 681.94],
                             "final_return_ci_low": [np.float64("nan"), np.float64(855.31)]})
    rows = numbers_markdown(one_seed).splitlines()
    assert rows[2] == "| gat_ds_rn | – | – |"
    assert rows[3] == "| tgr | 681.9 | 855.3 |"
    assert "nan" not in numbers_markdown(one_seed)
