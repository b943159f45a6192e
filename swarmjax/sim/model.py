"""The thesis's open readings (``Model``) and the chain strategies as data.

Every reading is a named choice that travels to the compiled program as data
(``swarmjax.sim.knobs``), so one compile serves them all; docs/model.md, "Open readings", says
why each default.
"""

import dataclasses

# Multipliers of a positioned chain-member's behaviour terms (each times its gain of Params):
# adjust distance to the previous member (g_ad), avoid collisions (g_ac), adjust angle (g_al),
# merge (g_me), and move perpendicular for the last member that sees no explorer (g_mp_last).
# A new strategy is one more row.
MEMBER_TERMS = ("adjust", "avoid", "align", "merge", "lead")
STRATEGY_TERMS = {
    "static": dict(adjust=0.0, avoid=0.0, align=0.0, merge=0.0, lead=0.0),
    "aligning": dict(adjust=1.0, avoid=1.0, align=1.0, merge=1.0, lead=0.0),
    "moving": dict(adjust=1.0, avoid=1.0, align=1.0, merge=1.0, lead=1.0),
}

# Condition 2 (a chain-member leaves its chain), readings of "only the previous chain colour
# detected": index = Knobs.code("leave_rule").
LEAVE_RULES = (
    "only_previous",  # the previous member is perceived, and nothing of any other colour
    "nothing_else",  # nothing of any colour but the previous one (the previous may be unseen)
    "tail_no_explorer",  # the two restrictions the thesis explains: no next colour (the robot
    # is a tail), no robot with its LEDs off (explorers rely on it); and no prey
)
# Under leave_rule=tail_no_explorer, condition 2's second restriction ("no explorer in its
# neighbourhood") counts the robots with their LEDs off that a tail perceives...
LEAVE_NEIGHBOURHOOD = (
    "camera",  # ...anywhere in view (within d_camera)
    "d_chain",  # ...at most d_chain away (perceived): no farther than its chain's members stand
    "proximity",  # ...within its proximity sensors' reach (perceived distance at most r_sbot +
    # proximity_range): an explorer circling it at d_expl, not one passing at a chain's distance
)
# A joiner (CHAIN_LAST, not yet positioned) goes back to exploring when...
JOINER_GIVE_UP = (
    "crowded_or_lost",  # ...it perceives more than one chain-member, or loses its previous one
    "lost",  # ...it loses its previous member
)
# A joiner (CHAIN_LAST, not yet positioned) finds its place at d_chain from its previous member...
JOINER_MOTION = (
    "away",  # ...moving straight away from it (adjust distance to d_chain, avoid collisions)
    "circling",  # ...with the explorer's behaviours and d_chain as their distance: adjust
    # distance, move perpendicular (clockwise round it, gain g_mp) and avoid collisions, so it
    # spirals out round the member it joined
)
# A positioned chain-member aligns (adjust angle, eq. 3.6) between its previous member and...
ALIGN_NEXT = (
    "closest",  # ...the closest robot of the next colour (the thesis's "closest ones")
    "beyond",  # ...the closest one of the next colour on its far side: more than 90 degrees
    # from the previous member's bearing, so a member of a chain alongside is not its next
)
# The first member of a chain, whose previous is the nest, aligns (adjust angle, eq. 3.6)...
HEAD_ALIGN = (
    "with_nest",  # ...between the nest and its next member, as any member between its neighbours
    "never",  # ...never: the nest is its reference for distance alone; members from the second on
    # align
)
# Condition 3 compares d_merge (3 cm) with the distance between two same-colour members...
MERGE_DISTANCE = (
    "body_gap",  # ...between their bodies, |c_i - c_j| - 2 r_sbot: touching members merge
    "perceived",  # ...as the camera returns it, to the other's rim (|c_i - c_j| - r_sbot), as
    # every other distance of the thesis: at least r_sbot (5.9 cm) at contact, so a merge never
    # completes and only the attraction (eq. 3.7) acts
)
# Condition 1 (a join needs exactly one chain-member perceived) and the crowded give-up (a
# joiner that perceives more than one) count...
JOIN_COUNT = (
    "with_nest",  # ...the nest as a chain-member: an explorer that sees the nest and a first
    # member sees two, so it joins a first member only once the nest is out of view
    "robots",  # ...lit robots only, and the nest only where no lit robot is in view (it is
    # where a robot that perceives no chain connects itself)
)
# A positioned chain-member that perceives no robot and not the nest (condition 6)...
MEMBER_ALONE = (
    "stays",  # ...keeps its place and its LEDs
    "lost",  # ...turns its LEDs off and is lost (LOST_ROBOTS), a backward explorer once found
)

# How a forward explorer's chance to join (condition 1) follows what it perceives (beyond the
# thesis: its future work asks for robots that adapt their probabilities to the situation)...
JOIN_ADAPTATION = (
    "fixed",  # ...not at all: P_expl->chain, the thesis's
    "crowding",  # ...the robots with their LEDs off it perceives, m of them: it joins with
    # probability 1 - (1 - P_expl->chain)^(1 + m), as if each of them gave it one more chance,
    # so explorers crowding round a chain join sooner and a lone one keeps the swept rate
)


@dataclasses.dataclass(frozen=True)
class Model:
  """Readings of the thesis where it is open (docs/model.md says why each default).

  leave_rule: condition 2, one of LEAVE_RULES; joiner_give_up: one of JOINER_GIVE_UP;
  member_alone: one of MEMBER_ALONE; align_next: one of ALIGN_NEXT; head_align: one of
  HEAD_ALIGN; joiner_motion: one of JOINER_MOTION; merge_distance: one of MERGE_DISTANCE;
  join_count: one of JOIN_COUNT; join_adaptation: one of JOIN_ADAPTATION (beyond the thesis);
  leave_neighbourhood: one of LEAVE_NEIGHBOURHOOD.
  """

  leave_rule: str = "tail_no_explorer"
  joiner_give_up: str = "crowded_or_lost"
  member_alone: str = "stays"
  align_next: str = "closest"
  head_align: str = "with_nest"
  joiner_motion: str = "circling"
  merge_distance: str = "body_gap"
  join_count: str = "with_nest"
  join_adaptation: str = "fixed"
  leave_neighbourhood: str = "camera"

  def __post_init__(self):
    for name, choices in CHOICES.items():
      value = getattr(self, name)
      if value not in choices:
        raise ValueError(f"model option {name} must be one of {', '.join(choices)}; "
                         f"got {value!r}")

  @classmethod
  def v1(cls) -> "Model":
    """The readings the first full grid (results/sweep-v1) was made with (the project's first)."""
    return cls(leave_rule="only_previous", joiner_give_up="crowded_or_lost",
               member_alone="stays", align_next="closest", head_align="with_nest",
               joiner_motion="away", merge_distance="body_gap", join_count="with_nest")



CHOICES = {"leave_rule": LEAVE_RULES, "joiner_give_up": JOINER_GIVE_UP,
           "member_alone": MEMBER_ALONE, "align_next": ALIGN_NEXT, "head_align": HEAD_ALIGN,
           "joiner_motion": JOINER_MOTION, "merge_distance": MERGE_DISTANCE,
           "join_count": JOIN_COUNT, "join_adaptation": JOIN_ADAPTATION,
           "leave_neighbourhood": LEAVE_NEIGHBOURHOOD}

STRATEGIES = tuple(STRATEGY_TERMS)
