"""render_state writes a PNG and render_episode an animated GIF with one frame per state."""
import jax
import jax.numpy as jnp
import numpy as np
from PIL import Image

from isli.env import make_params, reset, step_env
from isli.render import LEADER, PROBER, SWARM, render_episode, render_state


def _states(params, steps=4):
    _, st = jax.jit(reset)(jax.random.PRNGKey(0), params)
    f = jax.jit(step_env)
    out = [st]
    for t in range(steps - 1):
        _, st, _, _, _ = f(jax.random.PRNGKey(t), st, jnp.array([9, 6], jnp.int32), params)
        out.append(st)
    return out


def _has_colour(img, hex_colour, tol=40):
    rgb = np.asarray(img.convert("RGB"), np.int32)
    target = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)])
    return (np.abs(rgb - target).sum(-1) < tol).any()


def test_render_state_png(tmp_path):
    params = make_params({"num_agents": 6})
    path = render_state(_states(params, 1)[0], params, tmp_path / "frame.png")
    img = Image.open(path)
    assert img.format == "PNG" and img.size[0] > 100
    for colour in (SWARM, LEADER, PROBER):
        assert _has_colour(img, colour), colour


def test_render_episode_gif(tmp_path):
    params = make_params({"num_agents": 6})
    states = _states(params, 4)
    path = render_episode(states, params, tmp_path / "episode.gif")
    img = Image.open(path)
    assert img.format == "GIF" and img.n_frames == 4
    stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *states)  # one state with a time axis
    assert Image.open(render_episode(stacked, params, tmp_path / "stacked.gif")).n_frames == 4
