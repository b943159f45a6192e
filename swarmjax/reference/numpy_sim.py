"""Reference implementation: the controller of thesis chapter 3 written plainly in NumPy, one
robot at a time, stepping the same MJCF scene with MuJoCo's C engine (``mujoco.mj_step``).

It shares with the JAX path only the scene description (``world.build_mjcf``), the parameters,
and, when asked, the initial placement and the decision draws ``u`` (so that noise-free runs of
both can be compared step by step). Perception, the transition rules and the behaviours are
written again here, as if/else code that follows docs/model.md, sections 4-6, line by line.
"""

import contextlib
import dataclasses
import io
import math
import multiprocessing
import os
import time
from typing import Optional

import numpy as np

from swarmjax.checks import require
from swarmjax.sim.codes import Colour, State
from swarmjax.sim.model import STRATEGY_TERMS, Model
from swarmjax.sim.params import Params
from swarmjax.sim.physics import Physics
from swarmjax.sim.setup import Setup
from swarmjax.sim.world import build_mjcf, nest_position, prey_position

with contextlib.redirect_stdout(io.StringIO()):
  import mujoco

# MuJoCo C's Newton solver with one iteration and one line-search step is not converged in
# sustained contacts (overlaps up to 5.1 mm over 16 noisy 10-robot trials of 1,000 steps, against
# 1.3 mm with 4 + 4), unlike MJX's (within 0.1 mm of 4 + 4, tests/test_world.py). The reference
# is the yardstick, so it always runs the C solver with at least these iterations.
CONVERGED_SOLVER_ITERATIONS = 4


def reference_physics(physics: Physics) -> Physics:
  """``physics`` with the solver iterations raised to ``CONVERGED_SOLVER_ITERATIONS``."""
  return dataclasses.replace(
      physics, solver_iterations=max(physics.solver_iterations, CONVERGED_SOLVER_ITERATIONS),
      ls_iterations=max(physics.ls_iterations, CONVERGED_SOLVER_ITERATIONS))


FE, BE = State.FORWARD_EXPLORER, State.BACKWARD_EXPLORER
CL, CNL = State.CHAIN_LAST, State.CHAIN_NOT_LAST
LC, LR = State.LOST_CHAIN, State.LOST_ROBOTS
CHAIN_COLOURS = (Colour.BLUE, Colour.GREEN, Colour.RED)
NEXT = {Colour.NEST: Colour.BLUE, Colour.BLUE: Colour.GREEN, Colour.GREEN: Colour.RED,
        Colour.RED: Colour.BLUE}
PREVIOUS_ROBOT = {Colour.BLUE: Colour.RED, Colour.GREEN: Colour.BLUE, Colour.RED: Colour.GREEN}


class Robot:
  """One robot's registers."""

  def __init__(self):
    self.state = FE
    self.colour = Colour.NONE
    self.positioned = False
    self.saved = FE

  @property
  def lit(self):
    return self.state in (CL, CNL) and self.positioned

  @property
  def led(self):
    return self.colour if self.lit else Colour.EXPLORER


class Perceived:
  """One perceived object: scene index, colour, distance (to the perimeter) and bearing."""

  def __init__(self, index, colour, dist, bearing):
    self.index, self.colour, self.dist, self.bearing = index, colour, dist, bearing


class ReferenceTrial:
  """One trial. ``pose``: (n, 3) start; ``draws``: optional (T, n) decision draws."""

  def __init__(self, setup: Setup, params: Params, physics: Physics, pose, seed: int = 0,
               p_expl_chain: float = 0.01, p_chain_expl: float = 0.001, draws=None,
               model: Model = Model()):
    require(setup.n_obstacles == 0 and params.arena == "none" and not setup.dynamic_prey,
            "the reference simulates the thesis's empty plane and fixed prey: no obstacles, no "
            "arena, no prey that comes and goes")
    self.setup, self.p, self.physics = setup, params, reference_physics(physics)
    self.options = model
    self.terms = STRATEGY_TERMS[setup.strategy]
    self.model = mujoco.MjModel.from_xml_string(build_mjcf(setup, params, self.physics))
    self.data = mujoco.MjData(self.model)
    self.data.qpos[:] = np.asarray(pose, float).reshape(-1)
    mujoco.mj_forward(self.model, self.data)
    self.robots = [Robot() for _ in range(setup.n_robots)]
    self.p_ec, self.p_ce = p_expl_chain, p_chain_expl
    self.draws = draws
    self.rng = np.random.default_rng(seed)
    self.t = 0
    self.max_penetration = 0.0

  # --- the scene --------------------------------------------------------------------------
  def objects(self):
    """(centres (n_obj, 2), radii, colours, present) with robots, the nest and the prey."""
    n = self.setup.n_robots
    pose = self.data.qpos.reshape(n, 3)
    prey = prey_position(self.setup, self.p)
    centres = np.vstack([pose[:, :2], nest_position(), np.nan_to_num(prey, nan=1e6)])
    radii = np.array([self.p.r_sbot] * n + [self.p.r_nest, self.p.r_prey])
    colours = [r.led for r in self.robots] + [Colour.NEST, Colour.PREY]
    present = [True] * (n + 1) + [self.setup.has_prey]
    return centres, radii, colours, present

  def first_hits(self, i, angles):
    """For robot i, each ray's (distance to the first perimeter hit, object index or -1)."""
    centres, radii, _, present = self.objects()
    x, y, heading = self.data.qpos.reshape(-1, 3)[i]
    best = np.full(len(angles), np.inf)
    hit = np.full(len(angles), -1)
    for j in range(len(centres)):
      if j == i or not present[j]:
        continue
      rel = centres[j] - (x, y)
      along = rel[0] * np.cos(heading + angles) + rel[1] * np.sin(heading + angles)
      half_chord2 = radii[j]**2 - (rel @ rel - along**2)
      ok = (half_chord2 >= 0) & (along > 0)
      d = np.where(ok, np.maximum(along - np.sqrt(np.maximum(half_chord2, 0)), 0), np.inf)
      closer = d < best
      best[closer], hit[closer] = d[closer], j
    return best, hit

  def camera(self, i, noisy):
    """Objects robot i perceives (list of Perceived)."""
    p = self.p
    angles = np.arange(p.camera_bins) * (2 * np.pi / p.camera_bins)
    dist, hit = self.first_hits(i, angles)
    _, _, colours, present = self.objects()
    palette = [Colour.EXPLORER, *CHAIN_COLOURS, Colour.NEST] + (
        [Colour.PREY] if self.setup.has_prey else [])
    seen = []
    for j in range(len(colours)):
      rays = (hit == j) & (dist <= p.d_camera)
      if not rays.any():
        continue
      d = dist[rays].min()
      bearing = math.atan2(np.sin(angles[rays]).sum(), np.cos(angles[rays]).sum())
      colour = colours[j]
      if noisy:
        d *= max(1 + p.camera_distance_noise * self.rng.normal(), 0.0)
        if self.rng.uniform() < p.camera_colour_noise:
          colour = self.rng.choice([c for c in palette if c != colour])
      seen.append(Perceived(j, colour, d, bearing))
    return seen

  def proximity(self, i, noisy):
    p = self.p
    angles = np.arange(p.n_proximity) * (2 * np.pi / p.n_proximity)
    dist, _ = self.first_hits(i, angles)
    activation = np.clip(1 - (dist - p.r_sbot) / p.proximity_range, 0, 1)
    if noisy:
      activation = np.clip(activation + p.proximity_noise * self.rng.normal(size=len(angles)), 0,
                           1)
    return activation

  # --- the controller ---------------------------------------------------------------------
  @staticmethod
  def closest(objects):
    return min(objects, key=lambda o: o.dist) if objects else None

  def previous_candidates(self, robot, seen):
    """Blue: the nest if in view, else red robots; green and red: the preceding colour."""
    if robot.colour == Colour.BLUE:
      nest = [o for o in seen if o.colour == Colour.NEST]
      if nest:
        return nest
    return [o for o in seen if o.colour == PREVIOUS_ROBOT.get(robot.colour)]

  def join_probability(self, seen) -> float:
    """Condition 1's probability (Model.join_adaptation)."""
    if self.options.join_adaptation == "fixed":
      return self.p_ec
    explorers = sum(o.colour == Colour.EXPLORER for o in seen)
    return 1 - (1 - self.p_ec) ** (1 + explorers)

  def explorer_near(self, seen) -> bool:
    """A robot with its LEDs off within condition 2's neighbourhood (Model.leave_neighbourhood)."""
    reach = {"camera": np.inf, "d_chain": self.p.d_chain,
             "proximity": self.p.r_sbot + self.p.proximity_range}[
                 self.options.leave_neighbourhood]
    return any(o.colour == Colour.EXPLORER and o.dist <= reach for o in seen)

  def transition(self, i, robot, seen, u):
    """docs/model.md's table (section 5), first match wins, as plain branches."""
    p = self.p
    members = [o for o in seen if o.colour in (*CHAIN_COLOURS, Colour.NEST)]
    robots = [o for o in seen if o.colour in (Colour.EXPLORER, *CHAIN_COLOURS)]
    # Model.join_count: what condition 1 and the crowded give-up count
    lit_robots = [o for o in members if o.colour != Colour.NEST]
    counted = lit_robots if self.options.join_count == "robots" and lit_robots else members
    state = robot.state
    if state in (FE, BE):
      if not members and not robots:
        robot.saved, robot.state = state, LR
      elif not members:
        robot.saved, robot.state = state, LC
      elif state == FE and len(counted) == 1 and u < self.join_probability(seen):
        robot.state, robot.positioned = CL, False
        robot.colour = NEXT[counted[0].colour]
      elif state == BE and any(o.colour == Colour.NEST for o in seen):
        robot.state = FE
    elif state == CL and not robot.positioned:
      previous = self.closest(self.previous_candidates(robot, seen))
      crowded = len(counted) > 1 and self.options.joiner_give_up == "crowded_or_lost"
      if crowded or previous is None:
        robot.state = FE
      elif previous.dist >= p.d_chain:
        robot.positioned = True
    elif state in (CL, CNL):
      if (self.options.member_alone == "lost" and not members and not robots):
        robot.state, robot.positioned, robot.saved = LR, False, BE
        return
      candidates = self.previous_candidates(robot, seen)
      previous = self.closest(candidates)
      body = self.options.merge_distance == "body_gap"
      merge = previous is not None and any(
          o.colour == robot.colour and o.dist - (p.r_sbot if body else 0.0) < p.d_merge
          and _wrap(o.bearing - previous.bearing) < 0 for o in seen)
      nothing_else = all(o in candidates for o in seen)
      sees = lambda colour: any(o.colour == colour for o in seen)  # noqa: E731
      may_leave = {
          "only_previous": previous is not None and nothing_else,
          "nothing_else": nothing_else,
          "tail_no_explorer": not (sees(NEXT[robot.colour]) or self.explorer_near(seen)
                                   or sees(Colour.PREY)),
      }[self.options.leave_rule]
      if merge or (u < self.p_ce and may_leave):
        robot.state, robot.positioned = BE, False
      elif sees(NEXT[robot.colour]):
        robot.state = CNL
      else:
        robot.state = CL
    else:  # lost
      if members:
        robot.state = robot.saved
      elif robots:
        robot.state = LC
      else:
        robot.state = LR

  def behaviour(self, robot, seen, activation):
    """Summed motor-schema vector (2,) for the robot's (new) state."""
    p = self.p
    e = lambda a: np.array([math.cos(a), math.sin(a)])  # noqa: E731
    adjust = lambda o, target: (o.dist - target) / p.d_camera * e(o.bearing)  # noqa: E731
    perpendicular = lambda o: np.array([-math.sin(o.bearing), math.cos(o.bearing)])  # noqa: E731
    betas = np.arange(p.n_proximity) * (2 * np.pi / p.n_proximity)
    avoid = -(activation[:, None] * np.stack([np.cos(betas), np.sin(betas)], -1)).sum(0)
    state = robot.state
    if state in (FE, BE):
      members = sorted([o for o in seen if o.colour in (*CHAIN_COLOURS, Colour.NEST)],
                       key=lambda o: o.dist)
      if not members:  # gave up joining this step with nothing in view: it will be lost next
        return p.g_ac * avoid
      chosen = members[0]
      if len(members) > 1:
        a, b = members[0], members[1]
        b_further = b.colour == NEXT[a.colour] or (a.colour == Colour.NEST)
        a_further = a.colour == NEXT[b.colour] or (b.colour == Colour.NEST)
        # Forward: the one further along the sequence; backward: the other; same colour: closer.
        chosen = (b if b_further else a) if state == FE else (b if a_further else a)
      return (p.g_ad * adjust(chosen, p.d_expl) + p.g_mp * perpendicular(chosen)
              + p.g_ac * avoid)
    if state in (CL, CNL):
      previous = self.closest(self.previous_candidates(robot, seen))
      if previous is None:
        return np.zeros(2)
      if not robot.positioned:
        circles = self.options.joiner_motion == "circling"
        return (p.g_ad * adjust(previous, p.d_chain) + p.g_ac * avoid
                + (p.g_mp * perpendicular(previous) if circles else 0.0))
      t = self.terms
      force = t["adjust"] * p.g_ad * adjust(previous, p.d_chain) + t["avoid"] * p.g_ac * avoid
      following = self.closest([o for o in seen if o.colour == NEXT[robot.colour] and (
          self.options.align_next == "closest"
          or np.cos(o.bearing - previous.bearing) < 0)])
      head_skips = self.options.head_align == "never" and previous.colour == Colour.NEST
      if following is not None and not head_skips:
        force = force + t["align"] * p.g_al * (e(previous.bearing) + e(following.bearing))
      same = self.closest([o for o in seen if o.colour == robot.colour])
      if same is not None:
        pull = (p.d_camera - same.dist) / p.d_camera
        force = force + t["merge"] * p.g_me * pull * e(same.bearing)
      if state == CL and not any(o.colour == Colour.EXPLORER for o in seen):
        force = force + t["lead"] * p.g_mp_last * perpendicular(previous)
      return force
    if state == LC:
      robots = [o for o in seen if o.colour in (Colour.EXPLORER, *CHAIN_COLOURS)]
      return p.g_ad * sum((adjust(o, p.d_lost) for o in robots), np.zeros(2)) + p.g_ac * avoid
    return np.zeros(2)

  @staticmethod
  def wheels(force):
    """Thesis section 3.4.3.4."""
    m = min(math.hypot(force[0], force[1]), 1.0)
    a = math.atan2(force[1], force[0]) % (2 * math.pi)
    if a < math.pi / 2:
      return m * np.array([math.cos(2 * a), 1.0])
    if a < math.pi:
      return m * np.array([math.cos(2 * a - math.pi), -1.0])
    if a < 3 * math.pi / 2:
      return m * np.array([-1.0, -math.cos(2 * a)])
    return m * np.array([1.0, -math.cos(2 * a - math.pi)])

  # --- one control step -------------------------------------------------------------------
  def step(self):
    """Perceive, transition, behave, actuate and integrate, every robot from the same view."""
    n = self.setup.n_robots
    noisy = self.draws is None
    views = [self.camera(i, noisy) for i in range(n)]
    activations = [self.proximity(i, noisy) for i in range(n)]
    wheels = np.zeros((n, 2))
    for i, robot in enumerate(self.robots):
      u = self.draws[self.t, i] if self.draws is not None else self.rng.uniform()
      self.transition(i, robot, views[i], u)
      wheels[i] = self.wheels(self.behaviour(robot, views[i], activations[i]))
    forward = self.p.v_max * wheels.mean(1)
    yaw = self.p.v_max * (wheels[:, 1] - wheels[:, 0]) / self.p.wheel_separation
    self.data.ctrl[:] = np.stack([forward, np.zeros(n), yaw], -1).ravel()
    for _ in range(self.physics.substeps):
      mujoco.mj_step(self.model, self.data)
      if self.data.ncon:
        deepest = -self.data.contact.dist[:self.data.ncon].min()
        self.max_penetration = max(self.max_penetration, deepest)
    self.t += 1
    return wheels

  def states(self):
    return np.array([r.state for r in self.robots]), np.array([r.led for r in self.robots])


def _wrap(angle):
  return math.atan2(math.sin(angle), math.cos(angle))


def random_pose(rng, setup: Setup, params: Params):
  """Uniform non-overlapping placement within ``params.placement_radius`` of the nest
  (rejection sampling)."""
  prey = prey_position(setup, params)
  radius = params.placement_radius(setup.n_robots)
  centres = []
  while len(centres) < setup.n_robots:
    r, a = radius * math.sqrt(rng.uniform()), 2 * math.pi * rng.uniform()
    c = np.array([r * math.cos(a), r * math.sin(a)])
    if np.linalg.norm(c) < params.r_nest + params.r_sbot + 1e-3:
      continue
    if setup.has_prey and np.linalg.norm(c - prey) < params.r_prey + params.r_sbot + 1e-3:
      continue
    if any(np.linalg.norm(c - o) < 2 * params.r_sbot + 1e-3 for o in centres):
      continue
    centres.append(c)
  return np.column_stack([np.array(centres), rng.uniform(0, 2 * math.pi, setup.n_robots)])


def _one_trial(job):
  setup, params, physics, pose, seed, p_ec, p_ce, n_steps = job
  if pose is None:
    pose = random_pose(np.random.default_rng(seed), setup, params)
  trial = ReferenceTrial(setup, params, physics, pose, seed, p_ec, p_ce)
  start = time.perf_counter()
  for _ in range(n_steps):
    trial.step()
  states, leds = trial.states()
  return states, leds, trial.max_penetration, time.perf_counter() - start


def run_reference_batch(setup: Setup, poses, seeds, p_expl_chain, p_chain_expl, n_steps: int,
                        params: Params = Params(), physics: Physics = Physics(),
                        processes: Optional[int] = None):
  """Runs one reference trial per process over all CPU cores; returns, per trial, the final
  (states, LED colours, max penetration, seconds spent stepping). ``poses``: starts, or None
  for random placements."""
  poses = [None] * len(seeds) if poses is None else poses
  jobs = [(setup, params, physics, pose, int(seed), float(pe), float(pc), n_steps)
          for pose, seed, pe, pc in zip(poses, seeds, np.broadcast_to(p_expl_chain, len(seeds)),
                                        np.broadcast_to(p_chain_expl, len(seeds)))]
  with multiprocessing.get_context("spawn").Pool(processes or os.cpu_count()) as pool:
    return pool.map(_one_trial, jobs)
