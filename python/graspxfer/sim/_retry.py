"""The retry of sim.clearing (issue 29): where earlier picks failed, and which of a scene's plans to
try instead, by the planner's own choice rule among the plans away from those failures."""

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


def choose_plan(r, config, failed=(), radius: float = AVOID_RADIUS, by: str = "segment") -> tuple[int, int]:
    """The plan of ScenePlan `r` to try next when the camera-frame points `failed` are where
    earlier attempts failed (``target_point`` with `by`): (index into ``r.objects``, -1 for none;
    executable plans passed over because their own point lies within `radius` of a failed one).

    Among the other executable plans it is the planner's own choice rule (``plan_scene``, with
    `config` the planner's PlannerConfig), score for score and first in planning order on a tie:
    an uncovered object (``covered`` over ``max_covered``, prefer_accessible; no support plane:
    none is covered) before a covered one, a transferred grasp before a sampled one
    (prefer_known), then the chosen candidate's higher ``rank_score``. With no failures it is
    ``r.chosen_object``. Only the planner's outputs are read, so it works on stand-ins with
    ``objects`` (``ok()``, ``source``, ``candidates``, ``chosen``, ``T_camera_grasp``),
    ``object_indices``, ``covered`` and ``segmentation.objects[k].centroid``."""
    failed = np.asarray(list(failed), float).reshape(-1, 3)
    covered = list(r.covered)
    use_access = bool(config.prefer_accessible) and len(covered) > 0
    best, best_score, avoided = -1, -np.inf, 0
    for i, p in enumerate(r.objects):
        if not p.ok():
            continue
        if len(failed) and np.linalg.norm(failed - target_point(r, i, by), axis=1).min() <= radius:
            avoided += 1
            continue
        k = int(r.object_indices[i])
        # The planner's sum, in its order (the same doubles: ties fall as they fall there).
        score = (
            float(p.candidates[int(p.chosen)].rank_score)
            + (10.0 if config.prefer_known and str(p.source) == "transferred" else 0.0)
            + (0.0 if use_access and covered[k] > config.max_covered else 100.0)
        )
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
