# yaml-language-server: $schema=domain.schema.json
#
# The FETCH-POMDP user study (thesis chapter 4; MODEL.md sections 2-4).
#
# Frame (docs/domains.md): metres; origin on the table-top plane directly below the
# robot's face; x to the robot's right, y away from the robot towards the person, z up.
# Item positions are item centres. The thesis gives the spacing and the person's
# distance; everything else (heights, the arc's radius, where the row stands) is ours.
name: fetch
description: >-
  FETCH-POMDP (thesis ch. 4): a Baxter robot hands over one of six items, two black
  bowls, two green Expo markers and two silver spoons, identical in pairs, and may
  point at an item to ask "this one?".

items:
  - id: bowl_1
    name: black bowl 1
    words: [bowl, bowls, black, plastic, dish]
    attributes: {colour: black, type: bowl, material: plastic}
  - id: bowl_2
    name: black bowl 2
    words: [bowl, bowls, black, plastic, dish]
    attributes: {colour: black, type: bowl, material: plastic}
  - id: marker_1
    name: green marker 1
    words: [marker, markers, green, expo, pen]
    attributes: {colour: green, type: marker}
  - id: marker_2
    name: green marker 2
    words: [marker, markers, green, expo, pen]
    attributes: {colour: green, type: marker}
  - id: spoon_1
    name: silver spoon 1
    words: [spoon, spoons, silver, metal, shiny]
    attributes: {colour: silver, type: spoon, material: metal}
  - id: spoon_2
    name: silver spoon 2
    words: [spoon, spoons, silver, metal, shiny]
    attributes: {colour: silver, type: spoon, material: metal}

layouts:
  unambiguous:
    description: >-
      Along an arc of radius 1.0 m centred below the robot's face, neighbours 45 cm
      apart (chord), identical items three places apart; the person stands 1.22 m
      beyond the arc's apex (4.4.1).
    items:
      bowl_1: [-0.906, 0.422, 0.04]
      marker_1: [-0.629, 0.777, 0.01]
      spoon_1: [-0.225, 0.974, 0.01]
      bowl_2: [0.225, 0.974, 0.04]
      marker_2: [0.629, 0.777, 0.01]
      spoon_2: [0.906, 0.422, 0.01]
    person:
      head: [0.0, 2.22, 0.90]
      hand: [-0.11, 1.72, 0.42]
    robot:
      face: [0.0, 0.0, 0.90]
  ambiguous:
    description: >-
      In a line across the table 0.6 m in front of the robot, 15 cm apart, identical
      items side by side; the person stands 3.2 m beyond the line (4.4.1).
    items:
      bowl_1: [-0.375, 0.60, 0.04]
      bowl_2: [-0.225, 0.60, 0.04]
      marker_1: [-0.075, 0.60, 0.01]
      marker_2: [0.075, 0.60, 0.01]
      spoon_1: [0.225, 0.60, 0.01]
      spoon_2: [0.375, 0.60, 0.01]
    person:
      head: [0.0, 3.80, 0.90]
      hand: [-0.15, 3.26, 0.55]
    robot:
      face: [0.0, 0.0, 0.90]
default_layout: unambiguous

# The thesis gives no discount for FETCH; PVD's 0.99 (7.3.1).
discount: 0.99

modalities:
  language: {model: unigram, alpha: 0.2, p_l: 0.95}  # eq. 4.4, 4.5
  response: {model: fetch, p_l: 0.95}  # table 4.1, eq. 4.6
  # Head-to-wrist ray (4.3.2, eq. 4.7); no ray within 0.3 rad of any item is no gesture.
  gesture: {sigma: 0.15, p_g: 0.1, threshold: 0.3, origin: head}

# The positive and negative responses of 4.3.2.
response_words:
  positive: [yes, yeah, sure, yup]
  negative: [no, nope, other, not]

# Rewards from the table of 4.3.1. The point's duration (docs/domains.md): Baxter's arm moves
# above the item (4.3.1), 3.6 s (assumption: a quarter of 3.4.3's 14.6 s hand-over), then asks
# "this one?" (two words at 2.5 words/s, 0.8 s).
feedback:
  point: {enabled: true, reward: -6.0, duration_s: 4.4}
actions:
  wait: {reward: -1.0, duration_s: 0.5}
  pick: {reward_correct: 10.0, reward_wrong: -12.5, duration_s: 0.0}

transition: {name: static}  # i_d is fixed within a trial
policy: {name: sparse-sampling, depth: 2, width: 10}  # d = 2, n = 10 (4.3.3)

# The simulated person of `deixis simulate` and `deixis study fetch` (docs/simulation.md lists
# every parameter, its default and its source; the realistic person, the default, keeps the
# defaults of simulation.realistic). Only what FETCH's study fixes differs here.
simulation:
  speech: {word_error_rate: 0.15}  # CMU Pocketsphinx (4.3.2); the thesis gives no rate (assumption)
  gesture: {origin: head}  # the Kinect's head-to-wrist ray (4.3.2)
  answer: {p_truthful: 0.99}  # table 4.1
