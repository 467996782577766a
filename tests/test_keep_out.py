"""Keep-out half-spaces (collision constraints) in the solver."""

from __future__ import annotations

import numpy as np
import pytest

from dhm_posture.solve import KeepOut, PosturePredictor, SolverOptions, Target, Task, TaskDefinitionError


@pytest.fixture(scope="module")
def predictor(male):
    return PosturePredictor(male)


def test_keep_out_plane_is_respected(male, predictor):
    task = Task("r_palm", Target([0.5, -0.2, 0.6]))
    free = predictor.predict(task)
    assert free.feasible
    head_free = np.array(free.segment_frames["head"])[2, 3]
    limit = head_free + 0.03          # forbid the stooped head height the free posture uses
    opts = SolverOptions(keep_out_slots=4)
    r = predictor.predict(task, options=opts, keep_out=[KeepOut("head", [0, 0, 0], [0, 0, 1], limit)])
    assert r.feasible, r.reason
    head = np.array(r.segment_frames["head"])[2, 3]
    assert head >= limit - 1e-6
    assert r.task_position_error_m <= 1e-3
    # inactive slots change nothing: same optimum as without slots (same starts, same solver)
    r_inactive = predictor.predict(task, options=opts)
    assert r_inactive.lambda_overall == pytest.approx(free.lambda_overall, rel=1e-4)


def test_keep_out_needs_slots(predictor):
    task = Task("r_palm", Target([0.5, -0.2, 0.6]))
    with pytest.raises(TaskDefinitionError, match="keep_out_slots"):
        predictor.predict(task, keep_out=[KeepOut("head", [0, 0, 0], [0, 0, 1], 1.0)])


def test_keep_out_validation():
    with pytest.raises(TaskDefinitionError, match="normal"):
        KeepOut("head", [0, 0, 0], [0, 0, 0], 1.0)
