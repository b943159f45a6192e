"""The six-state controller: registers, transition conditions and the transition table as data.

A robot's *mode* refines its state by the ``positioned`` register, because a robot that is
joining a chain (CHAIN_LAST, LEDs off) obeys other rules than a positioned chain-member. Each
control step the robot evaluates every condition on its current perception, then the first row
of ``TABLE`` whose source modes include its mode and whose condition holds fires; if none fires
the robot keeps its state. docs/model.md (section 5) is the contract; the rows below are its table.
"""

import dataclasses
import enum

import jax
import jax.numpy as jnp
import numpy as np

from swarmjax.sim.codes import (
  Colour,
  State,
  is_chain_member_colour,
  is_chain_state,
  is_robot_colour,
  previous_mask,
  successor,
)
from swarmjax.sim.knobs import Knobs
from swarmjax.sim.params import Params
from swarmjax.sim.perception import Objects


class Mode(enum.IntEnum):
  FORWARD_EXPLORER = 0
  BACKWARD_EXPLORER = 1
  JOINING = 2  # CHAIN_LAST, not yet positioned: LEDs off, moving away from its previous member
  CHAIN_LAST = 3
  CHAIN_NOT_LAST = 4
  LOST_CHAIN = 5
  LOST_ROBOTS = 6


class Cond(enum.IntEnum):
  """Conditions evaluated per robot and step (thesis condition numbers in brackets)."""

  NO_MEMBER_NO_ROBOT = 0  # (6)
  NO_MEMBER_ROBOT = 1  # (5)
  JOIN = 2  # (1) exactly one chain-member and u < P_expl->chain
  GIVE_UP = 3  # joining: more than one chain-member, or the previous member not perceived
  REACHED = 4  # joining: previous member at >= d_chain
  NEST = 5  # (9)
  MERGE = 6  # (3) same colour at body gap < d_merge, clockwise of the previous neighbour
  LEAVE = 7  # (2) u < P_chain->expl and only the previous colour perceived
  NEXT = 8  # (7)
  NO_NEXT = 9  # (8)
  MEMBER = 10  # (4)
  ALONE = 11  # (6) for a positioned chain-member, where Model.member_alone is "lost"


class Effect(enum.IntEnum):
  NONE = 0
  SAVE = 1  # remember the explorer sub-state before getting lost
  JOIN = 2  # take the colour after the perceived member's, not positioned
  POSITION = 3  # light the LEDs
  UNCHAIN = 4  # leave the chain (or the joining phase)
  RESTORE = 5  # back to the remembered explorer sub-state
  LOSE = 6  # leave the chain lost, to come back as a backward explorer


EXPLORERS = (Mode.FORWARD_EXPLORER, Mode.BACKWARD_EXPLORER)
MEMBERS = (Mode.CHAIN_LAST, Mode.CHAIN_NOT_LAST)
LOST = (Mode.LOST_CHAIN, Mode.LOST_ROBOTS)
# (source modes, condition, target state (None: the remembered sub-state), effect); first match.
TABLE_ROWS = (
    (EXPLORERS, Cond.NO_MEMBER_NO_ROBOT, State.LOST_ROBOTS, Effect.SAVE),
    (EXPLORERS, Cond.NO_MEMBER_ROBOT, State.LOST_CHAIN, Effect.SAVE),
    ((Mode.FORWARD_EXPLORER,), Cond.JOIN, State.CHAIN_LAST, Effect.JOIN),
    ((Mode.JOINING,), Cond.GIVE_UP, State.FORWARD_EXPLORER, Effect.UNCHAIN),
    ((Mode.JOINING,), Cond.REACHED, State.CHAIN_LAST, Effect.POSITION),
    ((Mode.BACKWARD_EXPLORER,), Cond.NEST, State.FORWARD_EXPLORER, Effect.NONE),
    (MEMBERS, Cond.ALONE, State.LOST_ROBOTS, Effect.LOSE),
    (MEMBERS, Cond.MERGE, State.BACKWARD_EXPLORER, Effect.UNCHAIN),
    (MEMBERS, Cond.LEAVE, State.BACKWARD_EXPLORER, Effect.UNCHAIN),
    (MEMBERS, Cond.NEXT, State.CHAIN_NOT_LAST, Effect.NONE),
    (MEMBERS, Cond.NO_NEXT, State.CHAIN_LAST, Effect.NONE),
    (LOST, Cond.MEMBER, None, Effect.RESTORE),
    (LOST, Cond.NO_MEMBER_ROBOT, State.LOST_CHAIN, Effect.NONE),
    (LOST, Cond.NO_MEMBER_NO_ROBOT, State.LOST_ROBOTS, Effect.NONE),
)
RESTORE_TARGET = -1
TABLE_FROM = np.array([[m in row[0] for m in Mode] for row in TABLE_ROWS])  # (rows, modes)
TABLE_COND = np.array([row[1] for row in TABLE_ROWS], np.int32)
TABLE_TO = np.array([RESTORE_TARGET if row[2] is None else row[2] for row in TABLE_ROWS],
                    np.int32)
TABLE_EFFECT = np.array([row[3] for row in TABLE_ROWS], np.int32)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Controller:
  """Per-robot controller registers, each (n,) (or () for one robot).

  state: State code; colour: chain colour (BLUE/GREEN/RED) while in a chain state;
  positioned: LEDs lit; saved: explorer sub-state held before getting lost;
  anchor: scene index of the chain-member joined (n for the nest; -1 none), and join_step: the
  control step of the last join (bookkeeping for tests and metrics: the controller itself never
  reads them); failed: the robot has failed (``Knobs.failure_rate``): it stands still with its
  LEDs off and its registers frozen, for good.
  """

  state: jax.Array
  colour: jax.Array
  positioned: jax.Array
  saved: jax.Array
  anchor: jax.Array
  join_step: jax.Array
  failed: jax.Array = False


def initial_controller(n_robots: int) -> Controller:
  """Every robot starts as a forward explorer."""
  zeros = jnp.zeros(n_robots, jnp.int32)
  return Controller(state=zeros + State.FORWARD_EXPLORER, colour=zeros + Colour.NONE,
                    positioned=jnp.zeros(n_robots, bool), saved=zeros + State.FORWARD_EXPLORER,
                    anchor=zeros - 1, join_step=zeros - 1, failed=jnp.zeros(n_robots, bool))


def lit(ctrl: Controller):
  """Chain-members with their LEDs on (a failed robot's are off)."""
  return is_chain_state(ctrl.state) & ctrl.positioned & ~ctrl.failed


def fail(ctrl: Controller, new: Controller, row, u_fail, knobs: Knobs, params: Params):
  """Robot failures after one robot's transition: a robot that has failed, or fails now (a draw
  ``u_fail`` below ``failure_rate`` x ``t_control``, so a failure comes at a rate per second),
  keeps its registers from before the step and is marked failed. Returns (registers, row)."""
  failed = ctrl.failed | (u_fail < knobs.failure_rate * params.t_control)
  frozen = dataclasses.replace(ctrl, failed=jnp.asarray(True))
  out = jax.tree_util.tree_map(lambda a, b: jnp.where(failed, a, b), frozen, new)
  return out, jnp.where(failed, -1, row)


def led_colour(ctrl: Controller):
  """The colour others perceive: the chain colour when lit, EXPLORER otherwise."""
  return jnp.where(lit(ctrl), ctrl.colour, Colour.EXPLORER)


def mode(ctrl: Controller):
  refined = jnp.asarray([Mode.FORWARD_EXPLORER, Mode.BACKWARD_EXPLORER, Mode.CHAIN_LAST,
                         Mode.CHAIN_NOT_LAST, Mode.LOST_CHAIN, Mode.LOST_ROBOTS],
                        jnp.int32)[ctrl.state]
  return jnp.where((ctrl.state == State.CHAIN_LAST) & ~ctrl.positioned, Mode.JOINING, refined)


def closest(mask, objects: Objects):
  """(index, any) of the nearest perceived object within ``mask``."""
  return jnp.argmin(jnp.where(mask, objects.dist, jnp.inf)), mask.any()


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Neighbours:
  """What one robot makes of its perception for a chain colour: masks (n_obj,) bool over the
  perceived objects, and its closest previous member. ``neighbours`` derives it; the transition
  reads it for the robot's colour before the step, the behaviours for its colour after it (a
  join changes the colour in between).

  member: blue, green, red or the nest; robot: any robot, LEDs off or lit; previous: candidates
  for the previous member (codes.previous_mask); next: robots of the next colour; same: robots of
  this colour; prev: index of the closest previous candidate () int32, has_prev () bool.
  """

  member: jax.Array
  robot: jax.Array
  previous: jax.Array
  next: jax.Array
  same: jax.Array
  prev: jax.Array
  has_prev: jax.Array


def neighbours(colour, objects: Objects) -> Neighbours:
  """Neighbours of a robot of chain colour ``colour`` (scalar) in its perception (n_obj,)."""
  seen, perceived = objects.seen, objects.colour
  previous = previous_mask(colour, perceived, seen)
  prev, has_prev = closest(previous, objects)
  return Neighbours(member=seen & is_chain_member_colour(perceived),
                    robot=seen & is_robot_colour(perceived), previous=previous,
                    next=seen & (perceived == successor(colour)),
                    same=seen & (perceived == colour), prev=prev, has_prev=has_prev)


def counted_members(nb: Neighbours, knobs: Knobs):
  """(n_obj,) bool: the chain-members that condition 1 and the crowded give-up count
  (``Model.join_count``): all of them, the nest included, or the lit robots alone where one is in
  view (the nest otherwise)."""
  lit_robots = nb.member & nb.robot
  return jnp.where(knobs.reads("join_count", "robots") & lit_robots.any(), lit_robots, nb.member)


def wrap_angle(angle):
  """To (-pi, pi]."""
  return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


def conditions(ctrl: Controller, objects: Objects, nb: Neighbours, counted, u, knobs: Knobs,
               params: Params):
  """(len(Cond),) bool for one robot: its registers (scalars), perception (n_obj,), its
  neighbours for its current colour, the members it counts (``counted_members``) and the
  trial's knobs (scalars)."""
  seen, colour = objects.seen, objects.colour
  n_members = counted.sum()
  any_member, any_robot = nb.member.any(), nb.robot.any()
  prev, prev_seen = nb.prev, nb.has_prev
  # Model.merge_distance: the body gap, or the perceived distance (to the other's rim)
  gap = jnp.stack([objects.dist - params.r_sbot, objects.dist])[knobs.code("merge_distance")]
  clockwise = wrap_angle(objects.bearing - objects.bearing[prev]) < 0
  merge = prev_seen & (nb.same & (gap < params.d_merge) & clockwise).any()
  nothing_else = jnp.all(~seen | nb.previous)
  sees_next = nb.next.any()
  sees = lambda c: (seen & (colour == c)).any()  # noqa: E731
  explorers = seen & (colour == Colour.EXPLORER)
  # Model.leave_neighbourhood: how near an explorer must be to hold a tail in place
  reach = jnp.stack([jnp.inf, params.d_chain, params.r_sbot + params.proximity_range])
  near_explorer = (explorers & (objects.dist <= reach[knobs.code("leave_neighbourhood")])).any()
  may_leave = jnp.stack([prev_seen & nothing_else, nothing_else,
                         ~sees_next & ~near_explorer & ~sees(Colour.PREY)])
  give_up = jnp.stack([(n_members > 1) | ~prev_seen, ~prev_seen])
  p_join = join_probability(knobs.p_expl_chain, explorers.sum(), knobs)

  values = {
      Cond.NO_MEMBER_NO_ROBOT: ~any_member & ~any_robot,
      Cond.NO_MEMBER_ROBOT: ~any_member & any_robot,
      Cond.JOIN: (n_members == 1) & (u < p_join),
      Cond.GIVE_UP: give_up[knobs.code("joiner_give_up")],
      Cond.REACHED: prev_seen & (objects.dist[prev] >= params.d_chain),
      Cond.NEST: sees(Colour.NEST),
      Cond.MERGE: merge,
      Cond.LEAVE: (u < knobs.p_chain_expl) & may_leave[knobs.code("leave_rule")],
      Cond.NEXT: sees_next,
      Cond.NO_NEXT: ~sees_next,
      Cond.MEMBER: any_member,
      Cond.ALONE: ~any_member & ~any_robot & knobs.reads("member_alone", "lost"),
  }
  return jnp.stack([values[c] for c in Cond])


def join_probability(p_expl_chain, explorers_seen, knobs: Knobs):
  """Condition 1's probability (``Model.join_adaptation``): ``p_expl_chain``, or under
  "crowding" 1 - (1 - p_expl_chain)^(1 + m) for the m robots with their LEDs off perceived."""
  crowding = 1 - (1 - p_expl_chain) ** (1 + explorers_seen)
  return jnp.where(knobs.reads("join_adaptation", "crowding"), crowding, p_expl_chain)


def transition(ctrl: Controller, objects: Objects, u, knobs: Knobs, step, params: Params):
  """One robot's transition (scalars in ``ctrl`` and ``knobs``; ``objects`` arrays (n_obj,)).

  Returns the new registers and the index of the table row that fired (-1: none).
  """
  nb = neighbours(ctrl.colour, objects)
  counted = counted_members(nb, knobs)
  cond = conditions(ctrl, objects, nb, counted, u, knobs, params)
  fires = jnp.asarray(TABLE_FROM)[:, mode(ctrl)] & cond[jnp.asarray(TABLE_COND)]
  row = jnp.argmax(fires)
  fired = fires.any()
  effect = jnp.where(fired, jnp.asarray(TABLE_EFFECT)[row], Effect.NONE)
  target = jnp.asarray(TABLE_TO)[row]
  target = jnp.where(target == RESTORE_TARGET, ctrl.saved, target)
  state = jnp.where(fired, target, ctrl.state)

  joined_member = jnp.argmax(counted)  # the one chain-member counted when JOIN fires
  joins = effect == Effect.JOIN
  colour = jnp.where(joins, successor(objects.colour[joined_member]), ctrl.colour)
  unchains = (effect == Effect.UNCHAIN) | (effect == Effect.LOSE)
  positioned = jnp.where(effect == Effect.POSITION, True,
                         jnp.where(unchains | joins, False, ctrl.positioned))
  saved = jnp.where(effect == Effect.SAVE, ctrl.state,
                    jnp.where(effect == Effect.LOSE, State.BACKWARD_EXPLORER, ctrl.saved))
  new = Controller(state=state.astype(jnp.int32), colour=colour.astype(jnp.int32),
                   positioned=positioned, saved=saved.astype(jnp.int32),
                   anchor=jnp.where(joins, joined_member, ctrl.anchor).astype(jnp.int32),
                   join_step=jnp.where(joins, step, ctrl.join_step).astype(jnp.int32),
                   failed=ctrl.failed)
  return new, jnp.where(fired, row, -1)
