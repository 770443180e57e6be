"""Bootstrap intervals on samples whose intervals are known: points, a binomial, stratification, reproducibility."""

import numpy as np
import pytest

from ota_skill.evaluation.intervals import bootstrap_interval, stable_seed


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
