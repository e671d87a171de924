"""Figures of the simulated experiment, drawn on explicit matplotlib figures.

Every function returns a new :class:`matplotlib.figure.Figure` that belongs to no
pyplot state: nothing here selects a backend or touches ``pyplot``, so a
notebook's ``%matplotlib inline`` and a user's own plots are left as they were.
Show a figure in a notebook by making it a cell's value (or ``display(fig)``);
write it with :func:`save`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from qpslide.experiment.task import Task
from qpslide.experiment.trial import TIME_OUT, TrialResult

#: Marker and colour of each condition (scatter plots).
MARKERS = {
    "stop": ("o", "tab:red"),
    "stop-scaled": ("D", "tab:purple"),
    "slide": ("x", "tab:blue"),
    "slide-damper": ("+", "tab:cyan"),
    "sequential": ("s", "tab:orange"),
    "potential-field": ("^", "tab:green"),
}
#: Line style of each condition's path (top view): widths and dashes differ so
#: that identical paths (``slide`` and ``sequential`` often are) stay visible, the
#: wide translucent one under the dashed one.
PATH_STYLES: dict[str, dict[str, object]] = {
    "stop": {"lw": 1.0, "ls": "-"},
    "stop-scaled": {"lw": 1.0, "ls": "-."},
    "slide": {"lw": 4.0, "ls": "-", "alpha": 0.4},
    "slide-damper": {"lw": 1.2, "ls": "-"},
    "sequential": {"lw": 1.6, "ls": (0, (5, 2))},
    "potential-field": {"lw": 1.8, "ls": ":"},
}
#: Resolution of the PNG files [dots per inch].
DPI = 110


def save(figure: Figure, path: Path | str) -> Path:
    """Write ``figure`` as a PNG file at :data:`DPI`.

    Args:
        figure: A figure from this module (or any matplotlib figure).
        path: The file to write; its folder must exist.

    Returns:
        ``path``, as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    figure.savefig(path, dpi=DPI, format="png")
    return path


def time_vs_errors(results: list[TrialResult], operator: str) -> Figure:
    """Like the paper's Fig. 7/8: completion time against errors, one operator.

    Args:
        results: Trials of any operators and conditions; those of ``operator``
            are drawn.
        operator: ``"full"`` or ``"divided"``.

    Returns:
        The figure: a small mark per trial (one not completed is drawn at the
        time-out, :data:`~qpslide.experiment.trial.TIME_OUT` [s]) and a large mark
        with a black edge at each condition's mean.
    """
    fig = Figure(figsize=(6, 4.5))
    ax = fig.add_subplot()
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
            [t.mean()],
            [e.mean()],
            marker=marker,
            color=colour,
            s=260,
            linewidths=2.5,
            edgecolors="k" if marker not in ("x", "+") else None,
            zorder=3,
        )
    handles, labels = ax.get_legend_handles_labels()
    handles.append(
        Line2D([], [], ls="", marker="o", ms=13, mfc="0.85", mec="k", mew=1.5)
    )
    labels.append("large mark: mean")
    ax.legend(
        handles, labels, fontsize=8, title="small mark: one trial", title_fontsize=8
    )
    ax.set_xlabel("completion time [s] (not completed: time-out)")
    ax.set_ylabel(
        "errors (3 per collision" + (", colour task)" if operator == "divided" else ")")
    )
    ax.set_title(f"simulated operators, {operator} attention")
    fig.tight_layout()
    return fig


def top_view(task: Task, paths: Mapping[str, np.ndarray]) -> Figure:
    """Top view (x-y) of the scene and one end-effector path per condition.

    Args:
        task: The scene and way points.
        paths: End-effector path of each condition, shape (T, 3) [m], world.

    Returns:
        The figure. A path equal to one drawn before it says so in the legend.
    """
    fig = Figure(figsize=(6, 6))
    ax = fig.add_subplot()
    taken = [np.zeros(2)]  # where labels would collide: base, names, cylinders
    footprints = []  # the obstacles' outlines, 5 cm around, inside the axes
    for item in task.protected.obstacles:
        hull = _footprint(item)
        if hull is not None:
            footprints += [hull - 0.05, hull + 0.05]
            ax.add_patch(Polygon(hull, closed=True, color="0.75", label=None))
            at = np.array([hull[:, 0].mean(), hull[:, 1].max() - 0.01])
            ax.annotate(item.name, at, ha="center", va="top", fontsize=8)
            taken.append(at - [0, 0.02])
    for cyl in task.unprotected.obstacles:
        centre = np.asarray(cyl.center)[:2]
        ax.add_patch(Circle(centre, cyl.radius, color="k"))
        taken.append(centre)
    if task.moving is not None:  # --task moving: where the box waits, where it stays
        box = task.moving
        start, rest = box.at(None), box.at(box.duration)
        ax.add_patch(Polygon(_footprint(start), fill=False, ls="--", ec="tab:orange"))
        ax.add_patch(
            Polygon(_footprint(rest), color="tab:orange", alpha=0.6, label="moving box")
        )
        ax.annotate(
            "",
            rest.center[:2],
            start.center[:2],
            arrowprops={"arrowstyle": "->", "color": "tab:orange"},
        )
        taken += [start.center[:2], rest.center[:2]]
    drawn: dict[str, np.ndarray] = {}
    for condition, p in paths.items():
        colour = MARKERS.get(condition, ("", "k"))[1]
        style = PATH_STYLES.get(condition, {"lw": 1.0})
        same = [c for c, q in drawn.items() if np.array_equal(q, p)]
        label = condition + (f" (same path as {same[0]})" if same else "")
        ax.plot(p[:, 0], p[:, 1], color=colour, label=label, **style)  # type: ignore[arg-type]
        drawn[condition] = p
    w = task.waypoints
    ax.plot(w[:, 0], w[:, 1], "o", mfc="red", mec="blue", ms=9, label="way points")
    points = [np.asarray(p[:2]) for p in w]
    for i, p in enumerate(points, 1):
        others = taken + [q for q in points if q is not p]
        ax.annotate(
            f"W{i}",
            p + _free_offset(p, others),
            ha="center",
            va="center",
            fontsize=9,
            fontweight="bold",
        )
    ax.plot([0], [0], "k*", ms=12, label="robot base")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    seen = np.vstack([w[:, :2] - 0.1, w[:, :2] + 0.1, *footprints])
    ax.set_xlim(min(-0.7, seen[:, 0].min()), max(0.7, seen[:, 0].max()))
    ax.set_ylim(min(-0.95, seen[:, 1].min()), max(0.35, seen[:, 1].max()))
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("top view: protected (grey), unprotected cylinders (black)")
    fig.tight_layout()
    return fig


def _free_offset(
    point: np.ndarray, blockers: list[np.ndarray], distance: float = 0.045
) -> np.ndarray:
    """Of 8 directions, the label offset [m] farthest from every blocker."""
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False) + np.pi / 4
    offsets = distance * np.column_stack([np.cos(angles), np.sin(angles)])
    where = point + offsets
    blockers_ = np.array(blockers).reshape(-1, 2)
    clearance = np.linalg.norm(where[:, None, :] - blockers_[None], axis=2).min(axis=1)
    return offsets[int(np.argmax(clearance))]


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
