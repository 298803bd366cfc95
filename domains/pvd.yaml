# yaml-language-server: $schema=domain.schema.json
#
# The PVD-POMDP user study (thesis chapter 7; MODEL.md sections 2-4).
#
# Frame (docs/domains.md): metres; origin on the table-top plane directly below the
# robot's face; x to the robot's right, y away from the robot towards the person, z up.
# Item positions are item centres. The thesis gives the gaps and the person's
# distance; everything else (heights, the row's depth, centring) is ours.
name: pvd
description: >-
  PVD-POMDP (thesis ch. 7): a robot picks one of six items, three red Expo markers,
  two glass cups and a yellow rubber duck, and may ask by pointing, looking,
  highlighting the item with a mixed-reality sphere, or naming it aloud.

items:
  - id: duck
    name: yellow duck
    words: [duck, ducky, rubber, yellow, toy]
    attributes: {colour: yellow, type: duck, material: rubber}
  - id: marker_1
    name: red marker 1
    words: [marker, markers, red, expo, pen]
    attributes: {colour: red, type: marker}
  - id: glass_1
    name: glass 1
    words: [glass, glasses, cup, cups, clear]
    attributes: {colour: clear, type: glass}
  - id: glass_2
    name: glass 2
    words: [glass, glasses, cup, cups, clear]
    attributes: {colour: clear, type: glass}
  - id: marker_2
    name: red marker 2
    words: [marker, markers, red, expo, pen]
    attributes: {colour: red, type: marker}
  - id: marker_3
    name: red marker 3
    words: [marker, markers, red, expo, pen]
    attributes: {colour: red, type: marker}

layouts:
  table:
    description: >-
      One row across the table 0.6 m in front of the robot, centred on its centre line;
      gaps from left to right (as the robot sees it) 10, 40, 15, 45 and 10 cm: duck and
      marker, the two glasses (either side of the centre line), two markers (7.4.1).
      The person stands 2 m beyond the row.
    items:
      duck: [-0.60, 0.60, 0.045]
      marker_1: [-0.50, 0.60, 0.01]
      glass_1: [-0.10, 0.60, 0.06]
      glass_2: [0.05, 0.60, 0.06]
      marker_2: [0.50, 0.60, 0.01]
      marker_3: [0.60, 0.60, 0.01]
    person:
      head: [0.0, 2.60, 0.90]
      hand: [-0.13, 2.08, 0.49]
    robot:
      face: [0.0, 0.0, 0.90]

discount: 0.99  # 7.3.1

modalities:
  language: {model: pragmatic, alpha: 0.02, theta: 15.0, p_l: 0.1, max_words: 3}  # eq. 7.2, 7.3
  response: {model: pvd, p_r: 0.6, p_rc: 0.999}  # eq. 7.4-7.8
  # 7.3.2 has the gesture ray start at the hand (7.3.3 says head to hand).
  gesture: {sigma: 0.06, p_g: 0.3, origin: hand}  # eq. 7.9
  gaze: {sigma: 0.02, p_g: 0.8, origin: head, ignore_after_question_s: 1.0}  # eq. 7.10, p_e = 0.8

# 7.3.1 orders the costs point > look > highlight > wait; the values of look,
# highlight and speak are ours (MODEL.md). Durations (docs/domains.md): every question ends
# with "this one?" in the headphones (7.4.1), 0.8 s at 2.5 words/s; a point first moves the
# arm, 3.6 s (assumption, as FETCH's), a look turns the head, 1.0 s (assumption: "only the
# face and screen move", 7.3); a highlight's sphere appears at once ("no robot motion", 7.3);
# speak says "the duck?", two words. The study's conditions: control `--feedback none`,
# physical `--feedback point,look`, mixed reality `--feedback highlight` (the default here).
feedback:
  point: {enabled: false, reward: -6.0, duration_s: 4.4}
  look: {enabled: false, reward: -3.0, duration_s: 1.8, w0: 6.0, w1: 6.0}  # eq. 7.5, 7.6
  highlight: {enabled: true, reward: -2.0, duration_s: 0.8}
  speak: {enabled: false, reward: -3.0, duration_s: 0.8}
# 7.3.1 calls the pick rewards only "large"; these are FETCH's (4.3.1).
actions:
  wait: {reward: -1.0, duration_s: 0.5}
  pick: {reward_correct: 10.0, reward_wrong: -12.5, duration_s: 0.0}

transition: {name: static}  # i_d is fixed within a trial (7.3.1)
# The thesis solved PVD offline with Perseus (`deixis solve --solver perseus`);
# online sparse sampling is the default here.
policy: {name: sparse-sampling, depth: 2, width: 10}

# The simulated person of `deixis simulate` and `deixis study pvd` (docs/simulation.md lists
# every parameter, its default and its source; the realistic person, the default, keeps the
# defaults of simulation.realistic). Only what PVD's study fixes differs here.
simulation:
  speech: {word_error_rate: 0.05}  # Google Cloud Speech (7.3.3); the thesis gives no rate (assumption)
  gesture: {origin: hand}  # rays from the hand (7.3.2)
  gaze: {enabled: true, origin: head}  # the Magic Leap One's eye tracker (7.3.3)
  answer: {p_truthful: 0.999}  # p_rc (7.3.2)
