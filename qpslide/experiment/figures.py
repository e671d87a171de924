"""Figures of the simulated experiment (matplotlib, written as PNG files)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from qpslide.experiment.task import Task
from qpslide.experiment.trial import TIME_OUT, TrialResult

MARKERS = {
    "stop": ("o", "tab:red"),
    "slide": ("x", "tab:blue"),
    "slide-damper": ("+", "tab:cyan"),
    "sequential": ("s", "tab:orange"),
    "potential-field": ("^", "tab:green"),
}


def time_vs_errors(results: list[TrialResult], operator: str, path: Path) -> Path:
    """Like the paper's Fig. 7/8: completion time against errors.

    One mark per trial (not completed: at the time-out), larger marks for the means.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for condition, (marker, colour) in MARKERS.items():
        rs = [r for r in results if r.operator == operator and r.condition == condition]
        if not rs:
            continue
        t = np.array(
            [
                TIME_OUT if r.completion_time_s is None else r.completion_time_s
                for r in rs
            ]
        )
        e = np.array([r.error_score for r in rs], dtype=float)
        ax.scatter(t, e, marker=marker, color=colour, label=condition, s=30)
        ax.scatter(
            [t.mean()], [e.mean()], marker=marker, color=colour, s=220, linewidths=2.5
        )
    ax.set_xlabel("completion time [s] (not completed: time-out)")
    ax.set_ylabel(
        "errors (3 per collision" + (", colour task)" if operator == "divided" else ")")
    )
    ax.set_title(f"simulated operators, {operator} attention")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def top_view(task: Task, paths: dict[str, np.ndarray], path: Path) -> Path:
    """Top view (x-y) of the scene and one end-effector path per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    fig, ax = plt.subplots(figsize=(6, 6))
    for item in task.protected.obstacles:
        hull = _footprint(item)
        if hull is not None:
            ax.add_patch(Polygon(hull, closed=True, color="0.75", label=None))
            ax.annotate(item.name, hull.mean(axis=0), ha="center", fontsize=8)
    for cyl in task.unprotected.obstacles:
        ax.add_patch(Circle(np.asarray(cyl.center)[:2], cyl.radius, color="k"))
    for condition, p in paths.items():
        colour = MARKERS.get(condition, ("", "k"))[1]
        ax.plot(p[:, 0], p[:, 1], color=colour, lw=1, label=condition)
    w = task.waypoints
    ax.plot(w[:, 0], w[:, 1], "o", mfc="red", mec="blue", ms=9, label="way points")
    for i, p in enumerate(w, 1):
        ax.annotate(f"W{i}", p[:2] + 0.02, fontsize=9)
    ax.plot([0], [0], "k*", ms=12, label="robot base")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_xlim(min(-0.7, w[:, 0].min() - 0.1), max(0.7, w[:, 0].max() + 0.1))
    ax.set_ylim(min(-0.95, w[:, 1].min() - 0.1), max(0.35, w[:, 1].max() + 0.1))
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("top view: protected (grey), unprotected cylinders (black)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _footprint(item) -> np.ndarray | None:  # type: ignore[no-untyped-def]
    """The x-y convex hull of an obstacle's vertices (boxes and polyhedra)."""
    vertices = getattr(item, "vertices", None)
    if vertices is None and hasattr(item, "size"):
        half = np.asarray(item.size) / 2
        corners = np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
        rot = (
            np.eye(3)
            if getattr(item, "rotation", None) is None
            else np.asarray(item.rotation)
        )
        vertices = np.asarray(item.center) + (corners * half) @ rot.T
    if vertices is None:
        return None
    pts = np.asarray(vertices)[:, :2]
    return _hull2(pts)


def _hull2(pts: np.ndarray) -> np.ndarray:
    pts = np.unique(np.round(pts, 9), axis=0)
    if len(pts) < 3:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(points):  # type: ignore[no-untyped-def]
        out: list = []
        for p in points:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _turn(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Z of (b - a) x (c - a): > 0 for a left turn."""
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
