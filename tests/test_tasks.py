"""Planning tasks and the task tracker (flowmo.plan.tasks)."""


import numpy as np
import pytest

from flowmo.plan.tasks import GOAL_RADIUS, HOLD_STEPS, INSIDE, TASKS, TaskInstance, Tracker, sample_task
from flowmo.seeding import rng_for


@pytest.mark.parametrize("task", TASKS)
def test_task_instances(task):
    a = [sample_task(task, rng_for(3, "task", task, i)) for i in range(20)]
    b = [sample_task(task, rng_for(3, "task", task, i)) for i in range(20)]
    for x, y in zip(a, b):
        assert np.array_equal(x.start, y.start) and np.array_equal(x.goals, y.goals)
        assert np.all((x.goals >= INSIDE[0]) & (x.goals <= INSIDE[1]))
    n_goals = {"reach": 1, "station_keeping": 1, "square": 4, "zigzag": 5}[task]
    assert {len(t.goals) for t in a} == {n_goals}
    with pytest.raises(ValueError, match="unknown task"):
        sample_task("slalom", rng_for(0))


def test_tracker_advances_goals_and_holds_the_station():
    corners = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    route = TaskInstance("square", np.array([0.0, 0.0, 0.0]), corners)
    station = TaskInstance("station_keeping", np.array([0.0, 0.0, 0.0]), np.array([[2.0, 2.0]]))
    tr = Tracker([route, station])
    path = [[1.0, 0.1], [1.0, 1.0], [0.5, 1.0], [0.0, 1.0], [0.0, 0.0]]
    assert np.array_equal(tr.segment_start()[0], [0.0, 0.0]), "the first segment starts at the start pose"
    # the active segment after each step runs from the last goal reached ((0.5, 1) is within the radius of
    # (0, 1), so the fourth step reaches nothing new)
    segment_starts = [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 1.0], [0.0, 1.0]]
    for p, seg in zip(path, segment_starts):
        tr.update(np.array([p, [2.0 + GOAL_RADIUS * 0.5, 2.0]]))
        assert np.array_equal(tr.segment_start()[0], seg), (p, tr.segment_start()[0])
    assert tr.success[0] and tr.steps[0] == 5, "four corners in order; the last closes the square"
    assert not tr.success[1] and tr.hold[1] == 5
    for _ in range(HOLD_STEPS - 5):
        tr.update(np.array([[0.0, 0.0], [2.0, 2.0]]))
    assert tr.success[1] and tr.steps[1] == HOLD_STEPS
    # leaving the station resets the hold
    tr2 = Tracker([station])
    for k in range(HOLD_STEPS):
        tr2.update(np.array([[2.0, 2.0] if k != HOLD_STEPS // 2 else [5.0, 5.0]]))
    assert not tr2.success[0]
