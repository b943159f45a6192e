"""Integer codes for controller states and perceived colours, and the chain colour sequence."""

import enum

import jax.numpy as jnp


class State(enum.IntEnum):
  """The six controller states (docs/model.md, section 5)."""

  FORWARD_EXPLORER = 0
  BACKWARD_EXPLORER = 1
  CHAIN_LAST = 2
  CHAIN_NOT_LAST = 3
  LOST_CHAIN = 4
  LOST_ROBOTS = 5


class Colour(enum.IntEnum):
  """What a camera ray can return. EXPLORER: a robot with its LEDs off."""

  NONE = 0
  EXPLORER = 1
  BLUE = 2
  GREEN = 3
  RED = 4
  NEST = 5
  PREY = 6


N_STATES = len(State)
N_COLOURS = len(Colour)
CHAIN_COLOURS = (Colour.BLUE, Colour.GREEN, Colour.RED)

# Successor along nest -> blue -> green -> red -> blue ...; indexed by colour code.
# Codes that are not chain-members map to NONE.
_SUCCESSOR = [Colour.NONE] * N_COLOURS
_SUCCESSOR[Colour.NEST] = Colour.BLUE
_SUCCESSOR[Colour.BLUE] = Colour.GREEN
_SUCCESSOR[Colour.GREEN] = Colour.RED
_SUCCESSOR[Colour.RED] = Colour.BLUE
# Colour of the robot before a member of a given colour. A blue member's previous member is a red
# robot, or the nest for the first member of a chain (see ``is_previous``).
_PREDECESSOR = [Colour.NONE] * N_COLOURS
_PREDECESSOR[Colour.BLUE] = Colour.RED
_PREDECESSOR[Colour.GREEN] = Colour.BLUE
_PREDECESSOR[Colour.RED] = Colour.GREEN

SUCCESSOR = tuple(int(c) for c in _SUCCESSOR)
PREDECESSOR = tuple(int(c) for c in _PREDECESSOR)


def successor(colour):
  """Next colour in the chain sequence (array-valued)."""
  return jnp.asarray(SUCCESSOR, jnp.int32)[colour]


def predecessor(colour):
  """Colour of the previous *robot* of a chain-member of ``colour``."""
  return jnp.asarray(PREDECESSOR, jnp.int32)[colour]


def previous_mask(colour, perceived, seen):
  """(n_obj,) bool: perceived objects that are candidates for the previous member of a member of
  ``colour`` (scalar). For green and red: the preceding colour. For blue: the nest when it is
  perceived (the first member of a chain), otherwise red robots (a later blue member). The
  nest is preferred because it is unique; a bent chain can bring a red into a blue's view."""
  nest = seen & (perceived == Colour.NEST)
  robot = seen & (perceived == predecessor(colour))
  return jnp.where((colour == Colour.BLUE) & nest.any(), nest, robot)


def is_chain_member_colour(colour):
  """Blue, green, red or the nest: everything an explorer can navigate by."""
  return (colour >= Colour.BLUE) & (colour <= Colour.NEST)


def is_robot_colour(colour):
  """A robot of any kind: LEDs off or lit."""
  return (colour >= Colour.EXPLORER) & (colour <= Colour.RED)


def is_chain_state(state):
  return (state == State.CHAIN_LAST) | (state == State.CHAIN_NOT_LAST)
