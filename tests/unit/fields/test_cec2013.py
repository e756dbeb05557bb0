"""The CEC'2013 niching suite (bmo3d.fields.cec2013) and its bench (bmo3d.bench.cec2013)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from bmo3d.bench.cec2013 import PUBLISHED, bench_cec2013, count_global_optima, format_table, setting
from bmo3d.core.errors import BmoInputError
from bmo3d.fields.cec2013 import ACCURACIES, CEC2013Field, problem, problems

FUNCTIONS = [p.index for p in problems()]

#: The technical report's Table I: (D, global optima, optimum value, rho, MaxFEs) per function.
REPORT = {
    1: (1, 2, 200.0, 0.01, 50_000),
    2: (1, 5, 1.0, 0.01, 50_000),
    3: (1, 1, 1.0, 0.01, 50_000),
    4: (2, 4, 200.0, 0.01, 50_000),
    5: (2, 2, 1.031628453489877, 0.5, 50_000),
    6: (2, 18, 186.7309088310239, 0.5, 200_000),
    7: (2, 36, 1.0, 0.2, 200_000),
    8: (3, 81, 2709.093505572820, 0.5, 400_000),
    9: (3, 216, 1.0, 0.2, 400_000),
    10: (2, 12, -2.0, 0.01, 200_000),
    **{i: (2, n, 0.0, 0.01, 200_000) for i, n in ((11, 6), (12, 8), (13, 6))},
    **{i: (d, n, 0.0, 0.01, 400_000) for i, d, n in ((14, 3, 6), (15, 3, 8), (16, 5, 6), (17, 5, 8))},
    **{i: (d, n, 0.0, 0.01, 400_000) for i, d, n in ((18, 10, 6), (19, 10, 8), (20, 20, 8))},
}


@pytest.fixture(scope="module")
def fields():
    return {i: CEC2013Field(i) for i in FUNCTIONS}


def test_the_twenty_functions_carry_the_reports_settings():
    assert FUNCTIONS == list(range(1, 21))
    for i, (dim, optima, value, rho, fes) in REPORT.items():
        p = problem(i)
        assert (p.dim, p.optima, p.value, p.rho, p.max_fes) == (dim, optima, value, rho, fes), i
    assert problem(5).lo == (-1.9, -1.1) and problem(7).lo == (0.25, 0.25) and problem(20).hi == (5.0,) * 20
    with pytest.raises(BmoInputError, match="^function: expected"):
        problem(21)


@pytest.mark.parametrize("index", FUNCTIONS)
def test_every_known_optimum_evaluates_to_the_stated_value(fields, index):
    f, p = fields[index], problem(index)
    peaks = f.peaks()
    assert peaks.shape == (p.optima, p.dim)
    assert np.all((peaks >= f.bounds[0]) & (peaks <= f.bounds[1]))
    # F3's true maximum is 1 - 1.7e-7 (the report rounds it to 1.0); every other one is exact to 1e-8.
    assert np.max(np.abs(f.value(peaks) - p.value)) <= (2e-7 if index == 3 else 1e-8)
    if len(peaks) > 1:  # distinct optima: no two closer than the counting radius
        assert pdist(peaks).min() > p.rho
    # each is a maximum: nothing near it, nor anywhere in a random sample, reads better
    rng = np.random.default_rng(index)
    near = peaks[:, None, :] + rng.normal(scale=1e-4, size=(len(peaks), 8, p.dim))
    near = np.clip(near, f.bounds[0], f.bounds[1]).reshape(-1, p.dim)
    assert f.value(near).max() <= p.value + 1e-9
    assert f.value(rng.uniform(f.bounds[0], f.bounds[1], (2000, p.dim))).max() < p.value


def test_values_match_the_competitions_reference_code_at_fixed_points(fields):
    # values computed with the competition's own code (github.com/mikeagn/CEC2013, python3/) at 3 points each
    ref = json.loads((Path(__file__).parent / "data" / "cec2013_reference_values.json").read_text())
    for key, (points, values) in ref.items():
        got = fields[int(key)].value(np.array(points))
        assert np.allclose(got, values, rtol=1e-10, atol=1e-10), key


def test_the_weierstrass_terms_by_the_triple_angle_rule_are_the_reports_sum():
    """The composition's Weierstrass terms (one sine and the triple-angle rule) against the report's
    sum of 21 cosines in long double: no further off than the double-precision sum, near the optimum too."""
    from bmo3d.fields.cec2013 import _weierstrass_terms

    rng = np.random.default_rng(5)
    k = np.arange(21)
    for scale in (5.0, 1e-3, 1e-9):
        z = rng.uniform(-scale, scale, (500, 7))
        arg = 2 * np.pi * np.longdouble(3) ** k * (z.astype(np.longdouble)[..., None] + 0.5)
        exact = np.sum(np.longdouble(0.5) ** k * np.cos(arg), axis=-1)
        got = np.empty(z.shape)
        _weierstrass_terms(z, got)
        assert np.max(np.abs(got - exact)) < 2e-11, scale
    got = np.empty((1, 3))
    _weierstrass_terms(np.zeros((1, 3)), got)
    assert np.all(got == -np.sum(0.5**k))  # every cosine -1 at the optimum


def test_the_competitions_count_takes_one_seed_per_niche_within_the_accuracy():
    p = problem(2)  # five maxima of 1 at 0.1, 0.3, ...; rho 0.01
    f = CEC2013Field(2)
    x = np.array([[0.1], [0.1005], [0.3], [0.5 + 0.02], [0.7], [0.9]])
    fit = f.value(x)
    assert count_global_optima(x, fit, p, 1e-1) == 4  # 0.1 twice is one seed; 0.52 reads too low
    assert count_global_optima(f.peaks(), f.value(f.peaks()), p, 1e-5) == 5
    assert count_global_optima(np.zeros((0, 1)), np.zeros(0), p, 0.1) == 0
    worse = x.copy()
    worse[0] = 0.1 + 0.004  # the seed of the 0.1 niche now reads lower: still within 1e-1, not within 1e-5
    assert count_global_optima(worse, f.value(worse), p, 1e-5) == 3


def test_the_bench_scores_every_algorithm_at_the_same_budget():
    r = bench_cec2013(runs=2, functions=[2, 10], budget_fraction=0.05, workers=1)
    assert {(row["function"], row["algorithm"]) for row in r["rows"]} == {
        (i, a) for i in (2, 10) for a in ("paper", "niching", "gso")
    }
    for row in r["rows"]:
        s = setting(problem(row["function"]), 0.05)
        assert row["evaluations"] == s.agents * (s.iterations + 1) <= s.max_fes
        pr = [row["peak_ratio"][str(a)] for a in ACCURACIES]
        assert all(0.0 <= v <= 1.0 for v in pr) and pr == sorted(pr, reverse=True)
        assert all(row["success_rate"][str(a)] <= row["peak_ratio"][str(a)] for a in ACCURACIES)
    niching = {row["function"]: row for row in r["rows"] if row["algorithm"] == "niching"}
    assert niching[2]["peak_ratio"]["0.1"] == 1.0  # five equal peaks on a line: every run holds them
    text = format_table(r)
    assert "RS-CMSA-ESII 0.906" in text and "mean PR" in text
    assert PUBLISHED["NEA2"] == 0.746


def test_bench_coverage_cli_takes_the_suite_and_refuses_bad_input():
    bad = subprocess.run(
        [sys.executable, "-m", "bmo3d", "bench", "coverage", "--suite", "cec2014"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "--suite" in bad.stderr and "Traceback" not in bad.stderr
    neg = subprocess.run(
        [sys.executable, "-m", "bmo3d", "bench", "coverage", "--suite", "cec2013", "--runs", "0"],
        capture_output=True,
        text=True,
    )
    assert neg.returncode == 2 and "--runs" in neg.stderr and "Traceback" not in neg.stderr
    other = subprocess.run(
        [sys.executable, "-m", "bmo3d", "bench", "physics", "--suite", "cec2013"], capture_output=True, text=True
    )
    assert other.returncode == 2 and "--suite" in other.stderr and "Traceback" not in other.stderr


def test_the_suite_turns_on_the_cma_probe_and_its_jumps_which_stay_off_by_default():
    from bmo3d.algorithm.planner import BMOCfg
    from bmo3d.bench.cec2013 import niching_cfg, run_one

    cfg = niching_cfg(0.05)
    assert cfg.probe_shape == "cma" and cfg.probe_jumps == 0.2 and cfg.archive and cfg.polish_gap == 1e-3
    assert BMOCfg().probe_shape == "isotropic" and BMOCfg().probe_jumps is None and not BMOCfg().archive
    assert BMOCfg().polish_gap is None
    # Same seed, same answer (the probes' shapes and jumps come from the variant's seeded generator).
    assert run_one(9, "niching", 1, 0.02) == run_one(9, "niching", 1, 0.02)
