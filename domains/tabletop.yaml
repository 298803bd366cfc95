# yaml-language-server: $schema=domain.schema.json
#
# The Bayes filter of thesis chapter 3 (MODEL.md section 5): four objects on a table,
# no questions, a belief that lets the referenced object drift (eq. 3.7) at 14 Hz.
#
# Frame (docs/domains.md): metres; origin on the table-top plane directly below the
# robot's face; x to the robot's right, y away from the robot towards the person, z up.
# Item positions are item centres. The thesis says only "approximately one foot
# apart, forming four corners of a square" (3.4.2), "two on each side of the robot"
# (3.4.3) and "several feet" to the person; the rest is ours.
name: tabletop
description: >-
  Chapter 3's comprehension study: two bowls and two spoons on the corners of a
  square; the robot listens and watches both arms, and hands an object over once it
  is confident.

# Chapter 3 names a blue bowl, a silver spoon and words such as "metal", "shiny" and
# "bull" (speech recognition's "bowl"); the items are our reading of that.
items:
  - id: blue_bowl
    name: blue bowl
    words: [bowl, bowls, bull, blue, plastic]
    attributes: {colour: blue, type: bowl, material: plastic}
  - id: metal_bowl
    name: metal bowl
    words: [bowl, bowls, bull, metal, steel, shiny, silver]
    attributes: {colour: silver, type: bowl, material: metal}
  - id: metal_spoon
    name: silver spoon
    words: [spoon, spoons, silver, metal, steel, shiny]
    attributes: {colour: silver, type: spoon, material: metal}
  - id: wooden_spoon
    name: wooden spoon
    words: [spoon, spoons, wooden, wood, brown]
    attributes: {colour: brown, type: spoon, material: wood}

layouts:
  square:
    description: >-
      A 30 cm square centred on the robot's centre line, its near side 0.45 m in front
      of the robot; like objects on a diagonal. The person stands 1.5 m beyond the
      square's centre; elbow and wrist of the pointing (right) arm given.
    items:
      blue_bowl: [-0.15, 0.45, 0.04]
      metal_spoon: [0.15, 0.45, 0.01]
      wooden_spoon: [-0.15, 0.75, 0.01]
      metal_bowl: [0.15, 0.75, 0.04]
    person:
      head: [0.0, 2.10, 0.90]
      hand: [-0.12, 1.59, 0.44]
      elbow: [-0.15, 1.84, 0.54]
    robot:
      face: [0.0, 0.0, 0.90]

rate_hz: 14.0  # the filter's update rate (3.3)

modalities:
  # Chapter 3's smoothed unigram (eq. 3.6); it gives no epsilon, so FETCH's alpha.
  language: {model: unigram, alpha: 0.2, p_l: 0.95}
  # Elbow-to-wrist rays, sigma 1.0 rad (3.3.3). Each arm's ray is its own gesture
  # observation in a step, independent of the other's (eq. 3.2). Chapter 3 gives
  # neither p_g (its gesture term is only proportional, so p_g moves no belief) nor
  # the threshold theta of eq. 3.5: FETCH's 0.3 rad.
  gesture: {sigma: 1.0, p_g: 0.5, threshold: 0.3, origin: elbow}

# c of eq. 3.7, per step at rate_hz. (3.3.3 says this gives "approximately 10% drop in
# confidence per second"; per step at 14 Hz it is 1 - 0.9995^14, under 1 %.)
transition: {name: sticky, stay: 0.9995}

# One wait is one filter step at 14 Hz (our choice; no planner weighs the reward here).
actions:
  wait: {reward: -1.0, duration_s: 0.0714}

# No questions: hand the object over past 70 % belief (3.4.3).
policy: {name: no-feedback, threshold: 0.7}
