"""Bootstrap intervals on samples whose intervals are known: points, a binomial, stratification, reproducibility;
the IQM and the probability of improvement on hand-worked cases, and all of them against rliable's answers."""

import numpy as np
import pytest

from ota_skill.evaluation.intervals import (
    bootstrap_interval,
    iqm,
    mean_score,
    percentile_interval,
    probability_of_improvement,
    run_draws,
    run_scores,
    stable_seed,
)


def test_identical_outcomes_give_a_point():
    assert bootstrap_interval([[np.zeros(10)]], "zeros") == (0.0, 0.0)
    assert bootstrap_interval([[np.full(10, 10.0)], [np.full(5, 10.0)]], "tens") == (10.0, 10.0)


def test_a_binomial_sample_matches_its_normal_approximation():
    # 50 successes in 100: the mean's standard error is 0.05, so the 95% interval is about 0.50 -+ 0.098
    low, high = bootstrap_interval([[np.r_[np.ones(50), np.zeros(50)]]], "half")
    assert low == pytest.approx(0.402, abs=0.015) and high == pytest.approx(0.598, abs=0.015)


def test_one_success_in_ten_reaches_zero():
    low, high = bootstrap_interval([[np.r_[1.0, np.zeros(9)]]], "one in ten")
    assert low == 0.0 and high == pytest.approx(0.3)


def test_the_interval_is_reproducible_and_named():
    data = [[np.r_[np.ones(3), np.zeros(7)]]]
    assert bootstrap_interval(data, "a") == bootstrap_interval(data, "a")
    assert stable_seed("a") == stable_seed("a") != stable_seed("b")
    assert stable_seed("a") == 0xcabd1bca128197ca  # sha256("a") = ca978112ca1bbdca...: its first 8 bytes, little-endian


def test_tasks_are_strata_and_seeds_are_resampled():
    # one task always succeeds, one never: every draw keeps both, so the average is exactly 0.5
    assert bootstrap_interval([[np.ones(10)], [np.zeros(10)]], "strata") == (0.5, 0.5)
    # two seeds, each constant: only which seeds are drawn varies, so the mean is 0, 0.5 or 1
    low, high = bootstrap_interval([[np.zeros(10), np.ones(10)]], "seeds")
    assert (low, high) == (0.0, 1.0)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="at least one task"):
        bootstrap_interval([], "none")
    with pytest.raises(ValueError, match="seeds that have episodes"):
        bootstrap_interval([[np.zeros(0)]], "empty")
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_interval([[np.zeros(3)]], "x", confidence=1.0)


# ---- rliable's aggregates and comparisons ------------------------------------------------------------

def test_iqm_drops_a_quarter_at_each_end_of_the_pooled_runs():
    assert iqm([np.arange(8.0)]) == pytest.approx(3.5)  # 0..7: 2, 3, 4, 5 kept
    assert iqm([np.array([0.0, 1, 2]), np.array([3.0, 4, 5, 6, 7])]) == pytest.approx(3.5)  # tasks pooled
    assert iqm([np.array([0.0, 10.0, 1.0])]) == pytest.approx(11 / 3)  # int(3 / 4) = 0 dropped: the mean
    draws = np.array([[0.0, 1, 2, 3], [4.0, 4, 4, 8]])  # a leading axis of draws: one IQM per draw
    assert iqm([draws]).tolist() == [1.5, 4.0]


def test_probability_of_improvement_counts_ties_as_one_half():
    x, y = [np.array([1.0, 2.0])], [np.array([2.0, 3.0])]
    assert probability_of_improvement(x, y) == pytest.approx(1 / 8)  # only 2 = 2 of the four pairs, half
    assert probability_of_improvement(y, x) == pytest.approx(7 / 8)
    assert probability_of_improvement([np.array([0.3])], [np.array([0.3])]) == 0.5
    two = probability_of_improvement([np.array([1.0]), np.array([0.0])], [np.array([0.0]), np.array([0.0])])
    assert two == pytest.approx((1 + 0.5) / 2)  # averaged over tasks
    with pytest.raises(ValueError, match="same tasks"):
        probability_of_improvement(x, x + y)


def test_one_run_per_task_resamples_its_episodes_and_many_runs_their_seeds():
    one = run_draws([[np.r_[np.ones(5), np.zeros(5)]]], "one", resamples=2000)
    assert one[0].shape == (2000, 1)  # 5 of 10 episodes resampled: a binomial's mean 0.5 and std 0.158
    assert one[0].mean() == pytest.approx(0.5, abs=0.01) and one[0].std() == pytest.approx(0.158, abs=0.01)
    single = run_draws([[np.array([0.2]), np.array([0.7])]], "runs", resamples=2000)[0]  # one episode per run
    assert set(np.unique(single)) == {0.2, 0.7}  # the runs drawn with replacement, nothing else
    assert run_scores([[np.array([1.0, 0.0]), np.array([1.0, 1.0])]])[0].tolist() == [0.5, 1.0]
    draws = run_draws([[np.zeros(3)], [np.ones(3)]], "mean")
    assert percentile_interval(mean_score(draws)) == (0.5, 0.5)


RLIABLE_SCORES = {
    "a": [[0.1, 0.0, 0.5, 0.2], [0.3, 0.0, 0.4, 0.2], [0.2, 0.1, 0.6, 0.0], [0.0, 0.0, 0.5, 0.3], [0.2, 0.1, 0.3, 0.1]],
    "b": [[0.4, 0.1, 0.5, 0.3], [0.2, 0.0, 0.7, 0.4], [0.5, 0.2, 0.6, 0.2], [0.3, 0.1, 0.8, 0.5], [0.4, 0.0, 0.5, 0.3]],
    "c": [[0.9, 0.6, 1.0, 0.7], [0.8, 0.4, 0.9, 0.8], [1.0, 0.5, 0.9, 0.6], [0.7, 0.7, 1.0, 0.9], [0.9, 0.5, 0.8, 0.7]],
}
"""A fixed example in rliable's layout: per method, (5 runs x 4 tasks) scores, in tenths as SRs over 10 episodes are."""
RLIABLE_ANSWERS = {
    "a": {"mean": (0.205, 0.165, 0.245), "iqm": (0.18, 0.11, 0.23)},
    "b": {"mean": (0.35, 0.305, 0.395), "iqm": (0.35, 0.29, 0.41)},
    "c": {"mean": (0.765, 0.725, 0.805), "iqm": (0.79, 0.73, 0.84)},
    ("a", "b"): (0.19, 0.085, 0.315), ("a", "c"): (0.0, 0.0, 0.0), ("b", "c"): (0.005, 0.0, 0.03),
}
"""rliable 1.2.0's answers on `RLIABLE_SCORES` as (point, low, high), computed once in a scratch environment (rliable
1.2.0, arch 7.2.0, pandas 2.3.3, numpy 1.26.4, scipy 1.17.1; arch 7.2 does not import under the project's pandas 3):
``np.random.seed(0)``, then ``library.get_interval_estimates(scores, lambda s: np.array([metrics.aggregate_mean(s),
metrics.aggregate_iqm(s)]), reps=50000)`` for each method and ``get_interval_estimates({"x,y": (scores_x, scores_y)},
metrics.probability_of_improvement, reps=50000)`` for each pair (95% percentile intervals, its defaults)."""


def _runs(method: str) -> list[list[np.ndarray]]:
    """`RLIABLE_SCORES` of a method as this module takes them: per task, per run, its episodes (one: the score)."""
    scores = np.array(RLIABLE_SCORES[method])
    return [[np.array([s]) for s in scores[:, t]] for t in range(scores.shape[1])]


@pytest.mark.parametrize("method", ["a", "b", "c"])
def test_mean_and_iqm_agree_with_rliable(method):
    runs = _runs(method)
    draws = run_draws(runs, method)
    for statistic, function in (("mean", mean_score), ("iqm", iqm)):
        point, low, high = RLIABLE_ANSWERS[method][statistic]
        assert float(function(run_scores(runs))) == pytest.approx(point, abs=1e-12)  # the same estimator
        # the same bootstrap (one episode per run: runs resampled within each task), other random draws: the
        # ends agree within the Monte Carlo error of 10,000 and 50,000 draws (about 0.003 here)
        assert percentile_interval(function(draws)) == pytest.approx((low, high), abs=0.01)


@pytest.mark.parametrize("x, y", [("a", "b"), ("a", "c"), ("b", "c")])
def test_probability_of_improvement_agrees_with_rliable(x, y):
    point, low, high = RLIABLE_ANSWERS[(x, y)]
    assert float(probability_of_improvement(run_scores(_runs(x)), run_scores(_runs(y)))) == pytest.approx(point,
                                                                                                          abs=1e-12)
    draws = probability_of_improvement(run_draws(_runs(x), x), run_draws(_runs(y), y))  # independent draws
    assert percentile_interval(draws) == pytest.approx((low, high), abs=0.01)
