"""Pictures of the iSLI environment: one state as a PNG, an episode as a GIF (matplotlib + pillow).

Colours follow the paper's figure 1: swarm agents yellow, the leader green, the prober red; the
goal is a black star and the dashed red circle is the prober's interaction radius r_p.

    render_state(state, params, "frame.png")
    render_episode([state_0, state_1, ...], params, "episode.gif")
"""
from __future__ import annotations

import io
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

SWARM, LEADER, PROBER = "#f2c500", "#2ca02c", "#d62728"


def _unbatch(state):
    """numpy views of the fields a picture needs; state must be one env (p: (N, 2))."""
    p = np.asarray(state.p)
    if p.ndim != 2:
        raise ValueError(f"render expects one env's state with p of shape (N, 2), got {p.shape}; index the batch first")
    return p, np.asarray(state.theta), np.asarray(state.p_p), int(state.leader), np.asarray(state.goal), int(state.k)


def _bounds(states, margin=1.5):
    pts = [np.vstack([np.asarray(s.p), np.asarray(s.p_p)[None], np.asarray(s.goal)[None]]) for s in states]
    pts = np.vstack(pts)
    lo, hi = pts.min(0) - margin, pts.max(0) + margin
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    return centre - half, centre + half


def _draw(ax, state, params, lims):
    p, theta, p_p, leader, goal, k = _unbatch(state)
    ax.clear()
    followers = np.arange(len(p)) != leader
    arrow = 0.35
    for mask, colour, label in ((followers, SWARM, "swarm"), (~followers, LEADER, "leader")):
        ax.scatter(p[mask, 0], p[mask, 1], s=60, c=colour, edgecolors="k", linewidths=0.6, zorder=3, label=label)
        ax.quiver(p[mask, 0], p[mask, 1], arrow * np.cos(theta[mask]), arrow * np.sin(theta[mask]), angles="xy",
                  scale_units="xy", scale=1, width=0.004, color="k", zorder=2)
    ax.scatter([p_p[0]], [p_p[1]], s=90, c=PROBER, edgecolors="k", linewidths=0.6, zorder=4, label="prober")
    ax.add_patch(plt.Circle(tuple(p_p), float(params.r_p), fill=False, ls="--", color=PROBER, zorder=4))
    ax.scatter([goal[0]], [goal[1]], marker="*", s=220, c="k", zorder=3, label="goal")
    ax.set_xlim(lims[0][0], lims[1][0])
    ax.set_ylim(lims[0][1], lims[1][1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"step {k}  (t = {k * float(params.dt):.1f} s)")
    ax.legend(loc="upper right", fontsize=7, markerscale=0.6)


def render_state(state, params, path) -> str:
    """Draw one env's state (EnvState with p: (N, 2)) to a PNG at `path`; returns the path."""
    fig, ax = plt.subplots(figsize=(6, 6), dpi=100)
    _draw(ax, state, params, _bounds([state]))
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)
    return str(path)


def render_episode(states: Sequence, params, path, fps: int = 10) -> str:
    """Draw a sequence of one env's states as an animated GIF at `path` (fixed axes); returns the path.

    `states` is a list of EnvState, or one EnvState whose leaves carry a leading time axis.
    """
    if not isinstance(states, (list, tuple)):
        steps = np.asarray(states.p).shape[0]
        states = [type(states)(**{f: getattr(states, f)[t] for f in states.__dataclass_fields__}) for t in range(steps)]
    if not states:
        raise ValueError("render_episode needs at least one state")
    lims = _bounds(states)
    fig, ax = plt.subplots(figsize=(5, 5), dpi=80)
    frames = []
    for s in states:
        _draw(ax, s, params, lims)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        buf.seek(0)
        frames.append(Image.open(buf).convert("P", palette=Image.ADAPTIVE))
    plt.close(fig)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    return str(path)
