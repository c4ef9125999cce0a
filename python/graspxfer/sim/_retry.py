"""The retry of sim.clearing (issue 29): where earlier picks failed, and which of a scene's plans to
try instead, by the planner's own choice scores among the plans away from those failures."""

from __future__ import annotations

import numpy as np

#: m, default ``avoid_radius`` of clear_pile: a plan whose point (``target_point``) lies this near
#: (or nearer) a failed attempt's is taken for the same target. Half the size of the piles' smaller
#: objects, several times a point's jitter between renders of an unchanged pile.
AVOID_RADIUS = 0.03

#: What marks a target in retry_elsewhere's memory: the centroid of the plan's segment (the
#: default), or the planned grasp's position (another grasp on a failed object is then allowed).
AVOID_BY = ("segment", "grasp")


def target_point(r, i: int, by: str = "segment") -> np.ndarray:
    """The camera-frame point that stands for plan `i` of ScenePlan `r` in the failure memory:
    ``by="segment"``: the centroid of the segment it is on; ``"grasp"``: the planned grasp's
    position (``T_camera_grasp``'s translation)."""
    if by == "segment":
        return np.asarray(r.segmentation.objects[int(r.object_indices[i])].centroid, float).reshape(3)
    if by == "grasp":
        return np.asarray(r.objects[i].T_camera_grasp, float)[:3, 3].copy()
    raise ValueError(f"by: one of {AVOID_BY} expected, got {by!r}")


def choose_plan(r, failed=(), radius: float = AVOID_RADIUS, by: str = "segment") -> tuple[int, int]:
    """The plan of ScenePlan `r` to try next when the camera-frame points `failed` are where
    earlier attempts failed (``target_point`` with `by`): (index into ``r.objects``, -1 for none;
    executable plans passed over because their own point lies within `radius` of a failed one).

    Among the other executable plans it is the planner's own choice: the highest of
    ``r.choice_scores`` (``ScenePlan.choice_scores``, what ``plan_scene`` chose by; -inf for a
    plan with nothing executable), the first in planning order on a tie. With no failures it is
    ``r.chosen_object``. Only the planner's outputs are read, so it works on stand-ins with
    ``choice_scores``, ``objects`` (``T_camera_grasp``), ``object_indices`` and
    ``segmentation.objects[k].centroid``."""
    failed = np.asarray(list(failed), float).reshape(-1, 3)
    best, best_score, avoided = -1, -np.inf, 0
    for i, score in enumerate(r.choice_scores):
        if not np.isfinite(score):
            continue
        if len(failed) and np.linalg.norm(failed - target_point(r, i, by), axis=1).min() <= radius:
            avoided += 1
            continue
        if score > best_score:
            best, best_score = i, score
    return best, avoided


def planning_everything(planner):
    """`planner` when its config plans every object of a scene, else a copy that does (the same
    database, robot and config, ``plan_all_objects`` on): the retry needs every object's plan."""
    import graspxfer as gx

    config = getattr(planner, "config", None)
    if config is None or config.plan_all_objects:
        return planner
    config = gx.PlannerConfig.from_json(config.to_json())
    config.plan_all_objects = True
    return gx.Planner(planner.database, planner.robot, config)
