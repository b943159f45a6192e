"""Top-down pictures of a trial: nest, prey, obstacles, walls, robots coloured by LED state,
trajectories."""

import jax
import numpy as np

from swarmjax.sim import arena, world
from swarmjax.sim.codes import CHAIN_COLOURS, Colour, State
from swarmjax.sim.controller import led_colour, lit
from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup
from swarmjax.sim.trial import Trace, World, obstacle_field

LED_COLOURS = {Colour.EXPLORER: "white", Colour.BLUE: "tab:blue", Colour.GREEN: "tab:green",
               Colour.RED: "tab:red"}


def led_colours(trace: Trace, step: int) -> np.ndarray:
  """(n,) colour codes shown at ``step`` of a single-trial trace (controller.led_colour)."""
  return np.asarray(led_colour(jax.tree_util.tree_map(lambda x: x[step], trace.ctrl)))


def snapshots(trace: Trace, setup: Setup, params: Params, steps, path, title: str = "",
              trail: int = 300, seed: int = 0):
  """Saves a row of panels, one per control step in ``steps``, to ``path`` (PNG).

  ``trace`` is one trial's (no batch axis), of ``seed`` (whose draw places the obstacles).
  Each panel shows the last ``trail`` steps of every robot's path, the camera range of lit
  chain-members (dotted), in black outline robots whose LEDs are off, the obstacles in grey and
  the arena's walls.
  """
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  from matplotlib.lines import Line2D
  from matplotlib.patches import Circle

  steps = list(steps)
  fig, axes = plt.subplots(1, len(steps), figsize=(3.6 * len(steps), 4.2), squeeze=False)
  xy = trace.pose[..., :2]
  prey = world.prey_position(setup, params)
  lo = min(xy[..., 0].min(), xy[..., 1].min(), -1.0) - 0.2
  hi = max(xy[..., 0].max(), xy[..., 1].max(), 1.0) + 0.2
  if setup.has_prey:  # room for the prey wherever it stands (it comes and goes where dynamic)
    reach = np.hypot(*prey) + params.r_prey + 0.1
    hi = max(hi, reach)
    lo = min(lo, -reach) if setup.dynamic_prey else lo
  obstacles = np.asarray(obstacle_field(seed, World(setup, params, Physics()))[0])
  walls = arena.walls(params)
  corners = None
  if len(walls):
    lo, hi = min(lo, -params.arena_size - 0.1), max(hi, params.arena_size + 0.1)
    # a corner where each two neighbouring walls meet (each wall's line: n . x = offset)
    turn = np.roll(walls, -1, axis=0)
    det = walls[:, 0] * turn[:, 1] - walls[:, 1] * turn[:, 0]
    corners = np.stack([(walls[:, 2] * turn[:, 1] - turn[:, 2] * walls[:, 1]) / det,
                        (walls[:, 0] * turn[:, 2] - turn[:, 0] * walls[:, 2]) / det], -1)
    corners = np.concatenate([corners, corners[:1]])
  for ax, step in zip(axes[0], steps):
    ax.add_patch(Circle((0, 0), params.r_nest, color="gold", zorder=2))
    for centre in obstacles:
      ax.add_patch(Circle(tuple(centre), params.r_obstacle, color="0.45", zorder=2))
    if corners is not None:
      ax.plot(corners[:, 0], corners[:, 1], color="black", lw=1.5, zorder=2)
    if setup.has_prey and np.isfinite(trace.prey[step]).all():
      ax.add_patch(Circle(tuple(trace.prey[step]), params.r_prey, color="magenta", zorder=2))
    colours = led_colours(trace, step)
    start = max(0, step - trail)
    for i in range(xy.shape[1]):
      ax.plot(xy[start:step + 1, i, 0], xy[start:step + 1, i, 1], lw=0.6, color="0.6", zorder=1)
      face = LED_COLOURS.get(Colour(int(colours[i])), "white")
      ax.add_patch(Circle(tuple(xy[step, i]), params.r_sbot, facecolor=face, edgecolor="black",
                          lw=0.8, zorder=3))
      heading = trace.pose[step, i, 2]
      tip = xy[step, i] + params.r_sbot * np.array([np.cos(heading), np.sin(heading)])
      ax.plot([xy[step, i, 0], tip[0]], [xy[step, i, 1], tip[1]], color="black", lw=0.8,
              zorder=4)
      if colours[i] != Colour.EXPLORER:
        ax.add_patch(Circle(tuple(xy[step, i]), params.d_camera + params.r_sbot, fill=False,
                            ls=":", lw=0.5, color=face, zorder=1))
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_title(f"t = {step * params.t_control:.0f} s", fontsize=9)
    ax.tick_params(labelsize=7)
    bar_x, bar_y = lo + 0.08 * (hi - lo), lo + 0.06 * (hi - lo)  # 1 m scale bar
    ax.plot([bar_x, bar_x + 1.0], [bar_y, bar_y], color="black", lw=2, zorder=5)
    ax.text(bar_x + 0.5, bar_y + 0.03 * (hi - lo), "1 m", ha="center", fontsize=7)
  legend = [Line2D([], [], marker="o", ls="", ms=9, mfc="gold", mec="gold", label="nest"),
            Line2D([], [], marker="o", ls="", ms=6, mfc="white", mec="black",
                   label="explorer (LEDs off)")]
  legend += [Line2D([], [], marker="o", ls="", ms=6, mfc=LED_COLOURS[c], mec="black",
                    label=f"lit member, {c.name.lower()}") for c in CHAIN_COLOURS]
  legend.append(Line2D([], [], ls=":", color="0.4", label="camera range of a lit member"))
  if len(obstacles):
    legend.append(Line2D([], [], marker="o", ls="", ms=9, mfc="0.45", mec="0.45",
                         label="obstacle"))
  if setup.has_prey:
    legend.insert(1, Line2D([], [], marker="o", ls="", ms=9, mfc="magenta", mec="magenta",
                            label="prey"))
  fig.legend(handles=legend, loc="lower center", ncol=len(legend), fontsize=7, frameon=False)
  if title:
    fig.suptitle(title, fontsize=10)
  fig.tight_layout(rect=(0, 0.06, 1, 1))
  fig.savefig(path, dpi=110)
  plt.close(fig)


STATE_COLOURS = ("0.75", "0.45", "tab:orange", "tab:purple", "tab:red", "black")


def timeline(trace: Trace, params: Params, path: str, title: str = "") -> None:
  """Saves the diagnostics of one trial over time to ``path`` (PNG): robots per state (stacked),
  lit and connected members, and the steps where a connected member lost its link."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  state = trace.ctrl.state
  t = np.arange(state.shape[0]) * params.t_control
  is_lit = np.asarray(lit(trace.ctrl))
  connected = trace.connected
  breaks = (connected[:-1] & ~connected[1:] & is_lit[1:]).sum(1)
  fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True, constrained_layout=True)
  counts = np.stack([(state == s).sum(1) for s in State])
  top.stackplot(t, counts, colors=STATE_COLOURS, labels=[s.name.lower() for s in State])
  top.set_ylabel("robots")
  top.set_ylim(0, state.shape[1])
  top.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
  bottom.plot(t, is_lit.sum(1), color="tab:blue", label="lit members")
  bottom.plot(t, connected.sum(1), color="tab:green", label="connected to the nest")
  at = np.flatnonzero(breaks)
  bottom.plot(t[1:][at], np.full(at.size, -0.4), "|", color="tab:red", ms=6,
              label=f"link lost ({int(breaks.sum())})")
  bottom.set_ylim(-0.8, state.shape[1] + 0.3)
  bottom.set_ylabel("members")
  bottom.set_xlabel("time (s)")
  bottom.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
  if title:
    top.set_title(title)
  fig.savefig(path, dpi=110)
  plt.close(fig)
