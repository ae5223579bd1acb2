"""isli.report.ranking: whether the trained seeds rank the encoders, checked against numbers worked out by hand."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from isli.report import tables as report
from isli.report.ranking import anova_p, encoder_ranking, pooled_sd, seeds_to_separate, verdict, welch_p
from isli.runs.record import RunRecord
from test_report_tables import _eval_run, _seed_episodes

Z = 1.959963984540054 + 0.8416212335729143  # z_{0.975} + z_{0.8}


def test_seeds_to_separate_by_hand():
    """n = ceil(2 z^2 sd^2 / d^2) with z = 2.8016: a difference of one s.d. needs ceil(15.70) = 16 seeds per encoder;
    6.3 points at an s.d. of 7.0 points needs ceil(19.38) = 20; a zero or unknown spread gives no number."""
    assert 2 * Z ** 2 == pytest.approx(15.6978, abs=1e-4)
    assert seeds_to_separate(0.1, 0.1) == 16
    assert seeds_to_separate(0.063, 0.070) == 20
    assert seeds_to_separate(-0.063, 0.070) == 20  # the sign of the difference does not matter
    assert math.isnan(seeds_to_separate(0.0, 0.1)) and math.isnan(seeds_to_separate(0.1, math.nan))


def test_welch_p_and_anova_p_by_hand():
    """[1, 2, 3] against [4, 5, 6]: means 2 and 5, each variance 1, so t = -3 / sqrt(2/3) = -3.674 with Welch's
    df = (2/3)^2 / (2 (1/3)^2 / 2) = 4, p = 2 P(T_4 > 3.674) = 0.0213. With equal sizes and variances the
    one-way ANOVA is the same test: SS_between = 2 x 3 x 1.5^2 = 13.5 on 1 df, SS_within = 4 on 4 df, F = 13.5
    = t^2."""
    a, b = [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]
    assert welch_p(a, b) == pytest.approx(0.021312, abs=1e-5)
    assert anova_p([a, b]) == pytest.approx(welch_p(a, b))
    assert math.isnan(welch_p(a, [4.0])) and math.isnan(anova_p([a, [4.0]]))
    assert anova_p([a, b, [9.0]]) == pytest.approx(welch_p(a, b))  # a one-seed encoder is left out of the ANOVA


def test_pooled_sd_assumes_a_one_seed_encoder_spreads_as_the_other():
    """s.d.s 0.1 and 0.2 pool to sqrt((0.01 + 0.04) / 2) = 0.158; a single seed borrows the other set's s.d."""
    assert pooled_sd([0.7, 0.8, 0.9], [0.4, 0.6, 0.8]) == pytest.approx(math.sqrt(0.025))
    assert pooled_sd([0.65], [0.4, 0.6, 0.8]) == pytest.approx(0.2)
    assert math.isnan(pooled_sd([0.65], [0.5]))


def _seed_rows(accuracies_by_arch: dict, experiment="arch_comparison_n19") -> pd.DataFrame:
    return pd.DataFrame([{"experiment": experiment, "estimator_mode": "snapshot", "variant": "", "prober": "learned",
                          "env_setting": "isli", "control_hz": 20.0, "arch": arch, "source_run": f"{arch}-{i}",
                          "seed": 0, "accuracy": acc, "chance": 1 / 19}
                         for arch, accs in accuracies_by_arch.items() for i, acc in enumerate(accs)])


def test_encoder_ranking_orders_by_mean_and_compares_each_encoder_with_tgr():
    rows = _seed_rows({"tgr": [0.4, 0.6, 0.8], "ds": [0.7, 0.8, 0.9], "gat_ds_rn": [0.65]})
    rank = encoder_ranking(rows).set_index("arch")
    assert list(rank.sort_values("rank").index) == ["ds", "gat_ds_rn", "tgr"]
    ds, rn, tgr = rank.loc["ds"], rank.loc["gat_ds_rn"], rank.loc["tgr"]
    assert ds["difference"] == pytest.approx(0.2) and ds["welch_p"] == pytest.approx(welch_p([0.7, 0.8, 0.9],
                                                                                              [0.4, 0.6, 0.8]))
    assert ds["seeds_to_separate"] == math.ceil(2 * Z ** 2 * 0.025 / 0.04)  # ceil(9.81) = 10
    assert rn["seeds"] == 1 and math.isnan(rn["welch_p"]) and rn["sd_assumed"] == pytest.approx(0.2)
    assert rn["seeds_to_separate"] == math.ceil(2 * Z ** 2 * 0.04 / 0.05 ** 2)  # ceil(251.2) = 252
    assert math.isnan(tgr["difference"]) and math.isnan(tgr["welch_p"])
    assert (rank["anova_p"] == anova_p([[0.4, 0.6, 0.8], [0.7, 0.8, 0.9]])).all()
    assert rank["chance"].tolist() == pytest.approx([1 / 19] * 3)
    (line,) = verdict(encoder_ranking(rows))
    assert "tgr does not come first (ds does)" in line and "no encoder is separated from tgr" in line


def test_encoder_ranking_names_the_encoders_the_seeds_separate_and_skips_conditions_without_tgr():
    rows = pd.concat([_seed_rows({"tgr": [0.80, 0.82, 0.81], "ds": [0.50, 0.52, 0.51]}),
                      _seed_rows({"ds": [0.5, 0.6], "gat_ds": [0.7, 0.8]}, experiment="no_reference")])
    rank = encoder_ranking(rows)
    assert set(rank["experiment"]) == {"arch_comparison_n19"}
    (line,) = verdict(rank)
    assert "tgr comes first" in line and "separated from tgr at the 0.05 level: ds" in line


def test_the_report_writes_the_ranking_of_encoders_evaluated_in_one_experiment(tmp_path):
    """Two eval records of one experiment, of a TGR and a DS run (the encoder read from each source run's
    config): encoder_ranking.csv and a ranking section with its verdict on RESULTS.md."""
    root, out = tmp_path / "outputs", tmp_path / "results"
    for arch, accs in (("tgr", [0.5, 0.6]), ("ds", [0.8, 0.9])):
        RunRecord(tmp_path / "trained" / arch).write_config({"arch": {"name": arch}, "seed": 0})
        episodes = _seed_episodes(accs)
        _eval_run(root, "arch_comparison_n19", episodes, name=arch)
        rec = RunRecord(root / "evals" / f"arch_comparison_n19-{arch}")
        rec.write_table("episodes.parquet", episodes)
        rec.update_summary(source_path=str(tmp_path / "trained" / arch), source_run=arch)
    report.build(root, out, log=lambda *_: None, evals=["arch_comparison_n19-tgr", "arch_comparison_n19-ds"],
                 identification_only=True)
    rank = pd.read_csv(out / "encoder_ranking.csv").set_index("arch")
    assert rank.loc["ds", "rank"] == 1 and rank.loc["ds", "difference"] == pytest.approx(0.3)
    assert rank.loc["ds", "welch_p"] == pytest.approx(welch_p([0.8, 0.9], [0.5, 0.6]))
    assert rank.loc["ds", "chance"] == pytest.approx(1 / 19)
    page = (out / "RESULTS.md").read_text()
    assert "## Ranking of the encoders" in page and "tgr does not come first (ds does)" in page
