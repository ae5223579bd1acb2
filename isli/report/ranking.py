"""Whether the trained seeds rank the encoders: each encoder's accuracy against a reference encoder's (the
paper's claim is that TGR comes first), Welch's t over seeds, a one-way ANOVA over the encoders with several
seeds, and how many seeds per encoder would tell each difference apart.

The unit is the trained seed, not the episode: 1000 episodes of one seed pin that seed's accuracy to about
3 points, while seeds of one recipe spread by 3-9 points (results/README.md), so an interval over episodes
would rank encoders that the recipe does not rank.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

RANKING_GROUP = ["experiment", "estimator_mode", "variant", "prober", "env_setting", "control_hz"]


def seeds_to_separate(difference: float, sd: float, alpha: float = 0.05, power: float = 0.8) -> float:
    """Seeds per encoder that a two-sided test at level `alpha` needs to detect a true `difference` of mean
    accuracy with probability `power`, each seed's accuracy spread by `sd` (normal approximation):

        n = ceil(2 (z_{1 - alpha/2} + z_{power})^2 sd^2 / difference^2)

    NaN where `sd` is unknown or the difference is 0."""
    if not (np.isfinite(sd) and np.isfinite(difference)) or difference == 0:
        return math.nan
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)
    return float(math.ceil(2 * z ** 2 * sd ** 2 / difference ** 2))


def welch_p(a, b) -> float:
    """Two-sided p of Welch's t test between two sets of seed accuracies (NaN with fewer than two in either)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size < 2 or b.size < 2:
        return math.nan
    return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def pooled_sd(a, b) -> float:
    """The s.d. a power calculation between `a` and `b` assumes: the root mean square of the two seed s.d.s, or
    the one set's s.d. where the other has a single seed (its spread assumed alike); NaN where neither has two."""
    sds = [float(np.std(x, ddof=1)) for x in (np.asarray(a, float), np.asarray(b, float)) if x.size > 1]
    return math.sqrt(sum(s * s for s in sds) / len(sds)) if sds else math.nan


def anova_p(groups: list) -> float:
    """One-way ANOVA p over the encoders with at least two seeds (NaN with fewer than two such encoders)."""
    groups = [np.asarray(g, float) for g in groups if len(g) > 1]
    return float(stats.f_oneway(*groups).pvalue) if len(groups) > 1 else math.nan


def _against(acc: np.ndarray, ref: np.ndarray, is_reference: bool) -> dict:
    """An encoder's comparison with the reference's seeds (NaN on the reference's own row)."""
    if is_reference:
        return dict.fromkeys(("difference", "welch_p", "sd_assumed", "seeds_to_separate"), math.nan)
    diff, sd = float(acc.mean() - ref.mean()), pooled_sd(acc, ref)
    return {"difference": diff, "welch_p": welch_p(acc, ref), "sd_assumed": sd,
            "seeds_to_separate": seeds_to_separate(diff, sd)}


def encoder_ranking(rows: pd.DataFrame, reference: str = "tgr") -> pd.DataFrame:
    """Per condition with several encoders, one row per encoder (best mean first): seeds, mean and s.d. of its
    seeds' accuracies, its rank, and against `reference` the difference, Welch's p, the s.d. assumed
    (`pooled_sd`) and `seeds_to_separate`; `anova_p` over the condition's encoders with several seeds and the
    condition's chance (the mean of 1/N) are on every row of it. `rows` are per-seed rows
    (isli.report.seeds.per_seed_rows) with an `arch` column."""
    if rows.empty or "arch" not in rows:
        return pd.DataFrame()
    rows = rows.drop_duplicates(RANKING_GROUP + ["source_run", "seed"], keep="last")
    out = []
    for key, g in rows.groupby(RANKING_GROUP, sort=False):
        by_arch = {arch: a["accuracy"].to_numpy(float) for arch, a in g.groupby("arch", sort=False)}
        if len(by_arch) < 2 or reference not in by_arch:
            continue
        ref, anova = by_arch[reference], anova_p(list(by_arch.values()))
        order = sorted(by_arch, key=lambda arch: -by_arch[arch].mean())
        for rank, arch in enumerate(order, start=1):
            acc = by_arch[arch]
            out.append({**dict(zip(RANKING_GROUP, key)), "arch": arch, "rank": rank, "seeds": acc.size,
                        "accuracy_mean": float(acc.mean()),
                        "accuracy_sd": float(acc.std(ddof=1)) if acc.size > 1 else math.nan,
                        "reference": reference, **_against(acc, ref, is_reference=arch == reference),
                        "anova_p": anova, "chance": float(g["chance"].mean())})
    return pd.DataFrame(out)


def verdict(ranking: pd.DataFrame, alpha: float = 0.05) -> list[str]:
    """One sentence per condition: whether the reference comes first, and which encoders the seeds separate."""
    lines = []
    for key, g in ranking.groupby(RANKING_GROUP, sort=False):
        ref = g["reference"].iloc[0]
        first = g.loc[g["rank"] == 1, "arch"].iloc[0]
        apart = [a for a, p in zip(g["arch"], g["welch_p"]) if np.isfinite(p) and p < alpha]
        where = dict(zip(RANKING_GROUP, key))
        lines.append(f"{where['experiment']} ({where['variant'] or 'default'}, {where['env_setting']}): {ref} "
                     + ("comes first" if first == ref else f"does not come first ({first} does)")
                     + "; " + (f"separated from {ref} at the {alpha:g} level: {', '.join(apart)}" if apart
                               else f"no encoder is separated from {ref} at the {alpha:g} level")
                     + f"; ANOVA p = {g['anova_p'].iloc[0]:.2f}.")
    return lines
