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
