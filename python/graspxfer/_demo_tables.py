"""The demo report's tables (graspxfer.demo): per category, physics outcomes, one object's
transferred grasps, timings per stage, and every object's outcome as plain data."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .demo import DemoResult

STAGES = ("recognition", "transfer", "completion", "quality", "refinement", "total")


def result_records(res: DemoResult) -> list[dict]:
    """Every object's outcome as plain data without timings: what must not depend on the executor."""
    keys = ("category", "name", "predicted", "status", "points", "grasps", "executable", "physics", "physics_message")
    return [{k: getattr(r, k) for k in keys} for r in res.objects]


def category_table(res: DemoResult) -> tuple[list[str], list[list]]:
    """Table II: per category objects, mean points, mean CPD (recognition) time, grasps found, executable;
    with physics also the grasp success in simulation (held / objects), and an "all" row."""
    physics = res.physics_rate is not None
    headers = ["category", "objects", "mean points", "mean CPD time (s)", "grasps found", "executable", "accuracy"]
    if physics:
        headers.append("grasp success (physics)")
    rows = []
    for c in res.categories:
        rs = [r for r in res.objects if r.category == c]
        if not rs:
            continue
        rows.append(_category_row(c, rs, f"{100.0 * sum(r.predicted == c for r in rs) / len(rs):.1f}%", physics))
    if physics and res.objects:
        rows.append(_category_row("all", res.objects, f"{100.0 * res.accuracy:.1f}%", physics))
    return headers, rows


def _category_row(label: str, rs: list, accuracy: str, physics: bool) -> list:
    """A row of category_table for the objects `rs` (not empty): `label`, their count, mean points,
    mean CPD time, grasps found, executable, `accuracy` (the text of its cell) and, with `physics`,
    how many held in simulation."""
    row = [
        label,
        len(rs),
        round(float(np.mean([r.points for r in rs])), 1),
        round(float(np.mean([r.cpd_seconds for r in rs])), 3),
        sum(r.grasps for r in rs),
        sum(r.executable for r in rs),
        accuracy,
    ]
    if physics:
        held = sum(r.physics == "success" for r in rs)
        row.append(f"{held}/{len(rs)} ({100.0 * held / len(rs):.1f}%)")
    return row


def physics_table(res: DemoResult) -> tuple[list[str], list[list]]:
    """Simulated outcomes per category (success and each failure), with the paper's real-robot figure."""
    headers = [
        "category",
        "objects",
        "success",
        "collision",
        "missed",
        "slipped",
        "dropped",
        "no grasp",
        "per 20 trials",
    ]
    rows = []
    for c in list(res.categories) + ["all"]:
        rs = [r for r in res.objects if c == "all" or r.category == c]
        if not rs:
            continue
        counts = [
            sum(r.physics == k for r in rs)
            for k in ("success", "collision", "missed", "slipped", "dropped", "no grasp")
        ]
        rows.append([c, len(rs), *counts, f"{20.0 * counts[0] / len(rs):.1f}/20"])
    return headers, rows


def quality_table(plan) -> tuple[list[str], list[list]]:
    """Table I: one object's transferred grasps with their qualities."""
    headers = ["grasp", "isotropy Q", "epsilon", "antipodal", "distortion", "status"]
    rows = []
    for i, c in enumerate(plan.candidates):
        q = c.quality
        rows.append(
            [
                c.grasp.name + (" (chosen)" if i == plan.chosen else ""),
                round(q.isotropy, 4),
                round(q.epsilon, 4),
                round(q.antipodal_score, 4),
                round(float(c.transferred.distortion), 3),
                "ok" if c.rank_score >= 0 else c.rejection.split(":")[0],
            ]
        )
    return headers, rows


def timing_table(res: DemoResult) -> tuple[list[str], list[list]]:
    headers = ["stage", "median (ms)", "p90 (ms)"]
    rows = []
    for s in STAGES:
        v = [r.timings[s] for r in res.objects if s in r.timings]
        if v:
            rows.append([s, round(1e3 * float(np.median(v)), 1), round(1e3 * float(np.percentile(v, 90)), 1)])
    return headers, rows
