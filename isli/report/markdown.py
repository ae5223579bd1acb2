"""The result tables in a reader's units: percents, intervals in brackets, each identification row beside chance, its
oracle bound (the best oracle of its record and setting), the passive motion classifier and the paper."""
from __future__ import annotations

import math

import pandas as pd

from isli.probers.names import ORACLES as ORACLE_PROBERS
from isli.report.frames import markdown_table


def numbers_markdown(frame: pd.DataFrame, digits: int = 4) -> str:
    """Numbers to `digits` significant figures, a dash where there is none (the s.d. and interval of one seed);
    strings as they are."""
    if frame.empty:
        return "(none)"
    shown = frame.apply(lambda col: col.map(lambda x: _or_dash(x, f"{{:.{digits}g}}") if isinstance(x, float) else x))
    return markdown_table(shown)


def _or_dash(x, template: str) -> str:
    """x in `template`, or a dash where there is no number (None, NaN, inf)."""
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else template.format(x)


def _pct(x) -> str:
    return _or_dash(x if x is None else 100 * x, "{:.1f}%")


def _oracle_bound(head: pd.DataFrame) -> list:
    """Each row's oracle bound: the best accuracy of the oracles in the same record, setting and control rate."""
    columns = [_anchor(head, kind) for kind in ORACLE_PROBERS]
    return [max((x for x in xs if math.isfinite(x)), default=math.nan) for xs in zip(*columns)]


def _anchor(head: pd.DataFrame, prober: str) -> list:
    """Each row's reference accuracy: that of `prober` in the same record, env setting and control rate."""
    keys = ["eval_run", "env_setting", "control_hz"]
    ref = head[head["prober"] == prober].drop_duplicates(keys).set_index(keys)["accuracy"]
    return [ref.get(tuple(row), math.nan) for row in head[keys].itertuples(index=False)]


def headline_markdown(head: pd.DataFrame) -> str:
    """The identification table in a reader's units (percent, intervals in brackets); each row beside chance, its
    oracle bound (the best oracle), the passive motion classifier and the paper, where the record has them or
    borrows them (rows with a `measured_in`, isli.report.references: they give their numbers and are not shown)."""
    if head.empty:
        return "(none)"
    bound = pd.Series(_oracle_bound(head), index=head.index)
    passive = pd.Series(_anchor(head, "motion_classifier"), index=head.index)
    if "measured_in" in head:
        own = head["measured_in"].isna()
        head, bound, passive = head[own], bound[own], passive[own]
    view = pd.DataFrame({
        "experiment": head["experiment"], "variant": head["variant"], "posterior": head["estimator_mode"],
        # records of several trained runs (seeds, encoders) in one table: the row names the run it evaluated
        "run": head["source_run"] if "source_run" in head else "–",
        "prober": head["prober"], "setting": head["env_setting"],
        "Hz": head["control_hz"].map(lambda h: f"{h:g}"), "episodes": head["episodes"],
        "accuracy [95% CI]": [f"{_pct(a)} [{_pct(lo)}, {_pct(hi)}]"
                              for a, lo, hi in zip(head["accuracy"], head["ci_low"], head["ci_high"])],
        "argmax q": head["argmax_q"].map(_pct), "leader share": head["leader_share"].map(
            lambda x: f"{x:.2f}" if pd.notna(x) else "–"),
        "chance": head["chance"].map(_pct), "oracle bound": bound.map(_pct),
        "passive classifier": passive.map(_pct),
        "paper": head["paper_accuracy"].map(_pct),
        "ECE": head["ece"].map(lambda x: f"{x:.3f}" if pd.notna(x) else "–"),
        "other posterior, same episodes": head["other_posterior"],
        "mean conf.": head["mean_confidence"].map(lambda x: f"{x:.2f}" if pd.notna(x) else "–"),
        "identified": head["identified_fraction"].map(_pct),
        "median t_id (s)": head["median_time_to_id_s"].map(lambda x: f"{x:.1f}" if pd.notna(x) else "–"),
        "mean return": head["mean_return"].map(lambda x: f"{x:.0f}" if pd.notna(x) else "–"),
    })
    return markdown_table(view)


def seed_spread_markdown(spread: pd.DataFrame) -> str:
    view = pd.DataFrame({
        "experiment": spread["experiment"], "variant": spread["variant"], "posterior": spread["estimator_mode"],
        "prober": spread["prober"], "setting": spread["env_setting"], "seeds": spread["seeds"],
        "episodes / seed": spread["episodes_per_seed"],
        "mean accuracy [95% CI over seeds]": [f"{_pct(a)} [{_pct(lo)}, {_pct(hi)}]" for a, lo, hi
                                              in zip(spread["accuracy_mean"], spread["ci_low"], spread["ci_high"])],
        "s.d.": spread["accuracy_sd"].map(_pct), "per seed (source run / seed index)": spread["per_seed"],
        "mean argmax q": spread["argmax_q_mean"].map(_pct),
        "ECE mean / worst seed": [f"{m:.3f} / {w:.3f}" for m, w in zip(spread["ece_mean"], spread["ece_max"])],
        "chance": spread["chance"].map(_pct)})
    return markdown_table(view)


RANKING_TITLE = ("Ranking of the encoders over trained seeds (Welch's t against the reference; one-way ANOVA over "
                 "the encoders with several seeds; seeds per encoder to separate each difference at the 5% level "
                 "with 80% power, normal approximation)")


def ranking_markdown(ranking: pd.DataFrame) -> str:
    view = pd.DataFrame({
        "experiment": ranking["experiment"], "variant": ranking["variant"], "posterior": ranking["estimator_mode"],
        "setting": ranking["env_setting"], "rank": ranking["rank"], "encoder": ranking["arch"],
        "seeds": ranking["seeds"], "mean accuracy": ranking["accuracy_mean"].map(_pct),
        "s.d.": ranking["accuracy_sd"].map(_pct),
        "vs reference": [_or_dash(100 * d, "{:+.1f} points") for d in ranking["difference"]],
        "Welch p": ranking["welch_p"].map(lambda p: _or_dash(p, "{:.2f}")),
        "s.d. assumed": ranking["sd_assumed"].map(_pct),
        "seeds to separate": ranking["seeds_to_separate"].map(lambda n: _or_dash(n, "{:.0f}")),
        "ANOVA p": ranking["anova_p"].map(lambda p: _or_dash(p, "{:.2f}")), "chance": ranking["chance"].map(_pct)})
    return markdown_table(view)
