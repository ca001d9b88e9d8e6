"""Cross-seed selection and statistics, and the campaign's job table."""

import json

import numpy as np
import pytest

from train.campaign import JOBS, SEEDS, SHORT
from train.seeds import iqm, iqm_ci, shipped_run


def test_iqm_trims_a_quarter_each_side_and_its_ci_brackets_it():
    assert iqm([1.0, 2.0, 3.0, 100.0, 4.0, 5.0, 6.0, 7.0]) == pytest.approx(np.mean([3.0, 4.0, 5.0, 6.0]))
    assert iqm([1.0, 2.0, 6.0]) == pytest.approx(3.0)  # fewer than 4 values: nothing is trimmed
    lo, hi = iqm_ci([0.1, 0.2, 0.3, 0.4, 0.5])
    assert lo <= iqm([0.1, 0.2, 0.3, 0.4, 0.5]) <= hi and lo < hi
    assert iqm_ci([0.1, 0.2, 0.3]) == iqm_ci([0.1, 0.2, 0.3])  # fixed resampling seed


def test_the_shipped_seed_is_the_lowest_validation_score(tmp_path):
    runs = []
    for seed, score in ((0, 0.3), (1, 0.1), (2, 0.2)):
        run = tmp_path / f"s{seed}"
        (run / "best").mkdir(parents=True)
        (run / "best" / "selection.json").write_text(json.dumps({"score": score, "timesteps": 100}))
        runs.append(run)
    assert shipped_run(runs) == runs[1]
    with pytest.raises(ValueError, match="no best/selection.json"):
        shipped_run([tmp_path / "missing"])


def test_campaign_trains_three_seeds_of_each_shipped_recipe_on_every_id():
    names = {j.name for j in JOBS}
    assert len(names) == len(JOBS)
    for short in SHORT.values():
        for kind in ("ppo", "ars_residual"):
            assert {f"{kind}_{short}_s{s}" for s in SEEDS} <= names
    assert all(j.residual == ("residual" in j.name) for j in JOBS)
