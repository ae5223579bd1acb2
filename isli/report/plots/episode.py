"""Figures of single recorded episodes: posterior timelines, the disconnection test, snapshots, GIF."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.animation import PillowWriter
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from isli.report.plots.common import Written, new_figure, save_figure, style
from isli.report.frames import check_trajectory, disconnection_event, final_guess, pick_small_swarm_episode

SWARM, LEADER, PROBER = "#f5c400", "#1a9e3a", "#d62728"  # yellow swarm, green leader, red prober
GIF_MAX_BYTES = 5_000_000


def _draw_posteriors(ax, d: pd.DataFrame, hidden: list[int] = ()) -> int | None:
    """Followers as thin coloured lines (hidden agents dashed), the leader bold black; returns the leader."""
    leaders = d.loc[d["is_leader"].astype(bool), "agent"].unique()
    leader = int(leaders[0]) if len(leaders) else None
    agents = sorted(int(a) for a in d["agent"].unique() if a != leader)
    colors = dict(zip(agents, sns.color_palette("husl", max(len(agents), 1))))
    show_legend = len(agents) <= 12
    for a in agents:
        da = d[d["agent"] == a]
        gone = a in hidden
        ax.plot(da["time_s"], da["posterior"], color=colors[a], lw=1.1, ls="--" if gone else "-",
                label=(f"agent {a}" + (" (hidden)" if gone else "")) if show_legend else None)
    if leader is not None:
        dl = d[d["agent"] == leader]
        ax.plot(dl["time_s"], dl["posterior"], color="black", lw=2.8, zorder=5, label=f"leader (agent {leader})")
    ax.set(ylim=(-0.02, 1.02), xlabel="time (s)", ylabel="posterior $p(L = i)$")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7,
              title=None if show_legend else f"{len(agents)} followers (thin)")
    return leader


def fig_posterior_timeline(posterior: pd.DataFrame, out_dir: Path | str, *, prefer_n: int = 8,
                           footer: str | None = None, dpi: int = 150) -> Written:
    """The posterior of every agent over one episode of a small swarm (paper Fig. generalization_exp1).

    posterior: experiment, episode, time_s, agent, posterior, is_leader; the episode is picked
    with N == prefer_n if recorded, else the smallest N.
    """
    experiment, episode = pick_small_swarm_episode(posterior, prefer_n)
    d = posterior[(posterior["experiment"] == experiment) & (posterior["episode"] == episode)]
    d = d.sort_values("time_s")
    n = d["agent"].nunique()
    with style():
        fig = new_figure(7.0, 3.8, footer)
        ax = fig.add_subplot()
        leader = _draw_posteriors(ax, d)
        top = final_guess(d)
        if leader is None:
            verdict = ""
        elif len(top) > 1:
            verdict = f" · final posterior tied between {len(top)} agents" + (", the leader among them" if leader in top else "")
        else:
            verdict = " · final guess correct" if top[0] == leader else f" · final guess agent {top[0]} (wrong)"
        repeat = int(d["action_repeat"].iloc[0]) if "action_repeat" in d and len(d) else 1
        rate = f", action repeat {repeat}" if repeat != 1 else ""  # a 5 Hz episode says so
        ax.set_title(f"Leader posterior, N={n} ({experiment}{rate}, episode {episode})\n{verdict.lstrip(' ·')}",
                     fontsize=9)
    return save_figure(fig, out_dir, "posterior_timeline", dpi)


def fig_disconnection_timeline(posterior: pd.DataFrame, meta: dict, out_dir: Path | str, *,
                               episode=None, footer: str | None = None, dpi: int = 150) -> Written:
    """Posterior per agent with the disconnection marked and the leader's drop annotated.

    posterior: one recorded episode (or several; the first is used unless `episode` is given).
    meta: hide_time_s and hidden_agents (either may be missing; then `visible` tells).
    Paper Fig. disconnect_exp.
    """
    if episode is None:
        episode = posterior["episode"].iloc[0]
    d = posterior[posterior["episode"] == episode].sort_values("time_s")
    hide, hidden = disconnection_event(d, meta)
    if hide is None:
        raise ValueError("no disconnection: meta has no hide_time_s and every agent stays visible")
    with style():
        fig = new_figure(7.0, 3.8, footer)
        ax = fig.add_subplot()
        leader = _draw_posteriors(ax, d, hidden)
        names = ", ".join(map(str, hidden)) or "?"
        ax.axvline(hide, color="0.25", ls="--", lw=1.2)
        ax.text(hide, 0.5, f"agents {names} hidden ", rotation=90, ha="right", va="center", fontsize=8, color="0.25")
        title = f"Disconnection at t={hide:.1f} s (episode {episode})"
        if leader is not None:
            dl = d[d["agent"] == leader]
            before = dl[dl["time_s"] < hide]
            after = dl[dl["time_s"] >= hide]
            if len(before):
                t_b, p_b = before["time_s"].iloc[-1], before["posterior"].iloc[-1]
                ax.annotate(f"before: $p_L$={p_b:.1%}", xy=(t_b, p_b), xytext=(-24, -24 if p_b > 0.8 else 12),
                            textcoords="offset points", ha="right", fontsize=8, arrowprops={"arrowstyle": "->"})
            if len(after):
                i = after["posterior"].idxmin()
                t_m, p_m = after.loc[i, "time_s"], after.loc[i, "posterior"]
                ax.annotate(f"min after: $p_L$={p_m:.1%}", xy=(t_m, p_m), xytext=(12, -40 if p_m > 0.8 else -22),
                            textcoords="offset points", fontsize=8, arrowprops={"arrowstyle": "->"})
            parts = [f"before {p_b:.1%}" if len(before) else "", f"min after {p_m:.1%}" if len(after) else ""]
            title += "\nleader's posterior: " + " → ".join(p for p in parts if p)
        ax.set_title(title, fontsize=9)
    return save_figure(fig, out_dir, "disconnection_timeline", dpi)


def _views(traj: dict, smooth: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Per-step view centre (K, 2) and half-width (K,) framing the swarm and the prober.

    smooth > 1 averages both over that many steps, so an animation pans and zooms gently; the
    half-width is never below what keeps every agent and the prober in view.
    """
    pts = np.concatenate([traj["positions"], traj["prober"][:, None, :]], axis=1)  # (K, N+1, 2)
    centre = (pts.min(axis=1) + pts.max(axis=1)) / 2
    kernel = np.ones(smooth) / smooth

    def run_mean(x):
        pad = smooth // 2
        return np.convolve(np.pad(x, (pad, smooth - 1 - pad), mode="edge"), kernel, mode="valid")

    if smooth > 1:
        centre = np.stack([run_mean(centre[:, 0]), run_mean(centre[:, 1])], axis=1)
    reach = np.abs(pts - centre[:, None, :]).max(axis=(1, 2))
    half = np.maximum(reach * 1.15 + 2 * traj["r_p"], 1.5)
    if smooth > 1:
        half = np.maximum(run_mean(half), half)
    return centre, half


class _EpisodeFrame:
    """The artists of one episode view; `show(k)` moves them to step k (a snapshot or GIF frame)."""

    def __init__(self, ax, traj: dict, trail_s: float = 2.0):
        self.ax, self.t = ax, traj
        n = traj["positions"].shape[1]
        self.trail = max(1, int(round(trail_s / traj["dt"])))
        colors = [LEADER if i == traj["leader"] else SWARM for i in range(n)]
        self.trails = LineCollection([], colors=colors + [PROBER], lw=1.0, alpha=0.6)
        ax.add_collection(self.trails)
        ax.scatter(*traj["goal"], marker="*", s=160, color="tab:purple", edgecolor="black",
                   lw=0.6, zorder=4)
        self.goal_arrow = ax.annotate("goal", xy=(0, 0), xytext=(0, 0), fontsize=7, color="tab:purple",
                                      ha="center", va="center", zorder=7,
                                      bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
                                      arrowprops={"arrowstyle": "->", "color": "tab:purple"})
        self.agents = ax.scatter(np.zeros(n), np.zeros(n), s=55, c=colors, edgecolor="0.2", lw=0.6, zorder=5)
        self.prober = ax.scatter([0], [0], s=70, color=PROBER, edgecolor="0.2", lw=0.6, zorder=6)
        self.radius = Circle((0, 0), traj["r_p"], fill=False, ec=PROBER, ls="--", lw=1.0, zorder=6)
        ax.add_patch(self.radius)
        self.quiver = None
        if "headings" in traj:
            self.quiver = ax.quiver(np.zeros(n), np.zeros(n), np.ones(n), np.zeros(n), angles="xy",
                                    scale_units="xy", scale=1.0, width=0.004, color="0.25", zorder=5)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")

    def show(self, k: int, centre: np.ndarray, half: float) -> None:
        t = self.t
        pos, prober = t["positions"][k], t["prober"][k]
        k0 = max(0, k - self.trail)
        seg = [t["positions"][k0:k + 1, i] for i in range(pos.shape[0])] + [t["prober"][k0:k + 1]]
        self.trails.set_segments(seg)
        self.agents.set_offsets(pos)
        self.prober.set_offsets(prober[None])
        self.radius.set_center(prober)
        if self.quiver is not None:
            h = t["headings"][k]
            size = 0.12 * half
            self.quiver.set_offsets(pos)
            self.quiver.set_UVC(size * np.cos(h), size * np.sin(h))
        self.ax.set_xlim(centre[0] - half, centre[0] + half)
        self.ax.set_ylim(centre[1] - half, centre[1] + half)
        to_goal = t["goal"] - centre
        off = np.abs(to_goal).max() > half
        self.goal_arrow.set_visible(bool(off))
        if off:  # point at the goal from the edge of the view
            u = to_goal / np.linalg.norm(to_goal)
            self.goal_arrow.xy = tuple(centre + 0.97 * half * u)
            self.goal_arrow.set_position(tuple(centre + 0.62 * half * u))
            self.goal_arrow.set_text(f"goal {np.linalg.norm(to_goal):.0f} m")


def _legend_handles(r_p: float) -> list:
    def dot(color, label, marker="o"):
        return Line2D([], [], ls="", marker=marker, ms=8, mfc=color, mec="0.2", label=label)

    return [dot(SWARM, "swarm"), dot(LEADER, "leader"), dot(PROBER, "prober"),
            dot("tab:purple", "goal", "*"),
            Line2D([], [], color=PROBER, ls="--", label=f"interaction radius $r_p$={r_p:g} m")]


def fig_episode_snapshots(traj, out_dir: Path | str, *, panels: int = 6, trail_s: float = 2.0,
                          footer: str | None = None, dpi: int = 150) -> Written:
    """Six evenly spaced moments of one episode in a 2 x 3 grid (paper Fig. robot_exp_setup).

    traj: positions (K, N, 2), headings (K, N) optional, prober (K, 2), goal (2,), leader, r_p, dt.
    """
    t = check_trajectory(traj)
    steps = np.linspace(0, len(t["positions"]) - 1, panels).round().astype(int)
    centre, half = _views(t)
    with style():
        fig = new_figure(10.5, 7.6, footer)
        axes = fig.subplots(2, math.ceil(panels / 2)).ravel()
        for ax, k in zip(axes, steps):
            _EpisodeFrame(ax, t, trail_s).show(k, centre[k], half[k])
            ax.set_title(f"t = {k * t['dt']:.1f} s")
        fig.legend(handles=_legend_handles(t["r_p"]), loc="outside right upper", ncols=1, fontsize=8)
        n = t["positions"].shape[1]
        fig.suptitle(f"One episode, N={n}: prober (red) probing the swarm (yellow) for its leader (green)",
                     fontsize=11)
    return save_figure(fig, out_dir, "episode_snapshots", dpi)


def fig_episode_gif(traj, out_dir: Path | str, *, max_frames: int = 120, fps: int = 10,
                    trail_s: float = 2.0, footer: str | None = None, dpi: int = 80,
                    max_bytes: int = GIF_MAX_BYTES) -> Written:
    """The whole episode as a GIF (pillow writer), subsampled to <= max_frames; halves them while > max_bytes.

    dpi is capped at 80: the GIF is for a README or slides, and a frame at 80 dpi is ~30 kB.
    """
    t = check_trajectory(traj)
    dpi = min(dpi, 80)
    steps_total = len(t["positions"])
    centre, half = _views(t, smooth=max(1, int(round(1.0 / t["dt"]))))  # pan and zoom over ~1 s
    path = Path(out_dir) / "episode.gif"
    path.parent.mkdir(parents=True, exist_ok=True)
    with style():
        fig = new_figure(4.8, 5.0, footer, layout=None)  # fixed: the axes must not jitter between frames
        fig.subplots_adjust(left=0.15, right=0.97, top=0.9, bottom=0.14)
        ax = fig.add_subplot()
        frame = _EpisodeFrame(ax, t, trail_s)
        ax.legend(handles=_legend_handles(t["r_p"])[:3], loc="upper right", fontsize=6)
        while True:
            _write_gif(fig, ax, frame, path, _frame_steps(steps_total, max_frames), centre, half, t["dt"], fps, dpi)
            if path.stat().st_size <= max_bytes or max_frames <= 4:
                break
            max_frames //= 2
    return Written([path], figure=fig)


def _frame_steps(steps_total: int, max_frames: int) -> list[int]:
    """Every stride-th step, at most about max_frames of them, and always the last one."""
    stride = max(1, math.ceil(steps_total / max_frames))
    steps = list(range(0, steps_total, stride))
    if steps[-1] != steps_total - 1:
        steps.append(steps_total - 1)
    return steps


def _write_gif(fig, ax, frame, path: Path, steps, centre, half, dt: float, fps: int, dpi: int) -> None:
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k in steps:
            frame.show(k, centre[k], half[k])
            ax.set_title(f"t = {k * dt:5.1f} s", fontsize=9)
            writer.grab_frame()
