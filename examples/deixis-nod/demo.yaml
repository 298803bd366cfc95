# A small table for trying deixis-nod: two identical glasses and a duck.
# "glass" leaves the robot torn between the glasses; it highlights one, and a
# /nod or /shake settles which.
#
#   pip install ./examples/deixis-nod
#   deixis script examples/deixis-nod/demo.yaml "glass" "/nod"
name: nod-demo
description: Head nods answer the robot's highlight questions (the deixis-nod example plugin).
items:
  - {id: glass_1, name: left glass, words: [glass, cup], attributes: {type: glass, side: left}}
  - {id: glass_2, name: right glass, words: [glass, cup], attributes: {type: glass, side: right}}
  - {id: duck, name: rubber duck, words: [duck, yellow, rubber], attributes: {type: duck}}
layouts:
  table:
    items:
      glass_1: [-0.10, 0.50, 0.0]
      glass_2: [0.10, 0.50, 0.0]
      duck: [0.40, 0.50, 0.0]
    person: {head: [0.0, 1.50, 0.40], hand: [0.0, 1.30, 0.10]}
    robot: {face: [0.0, 0.0, 0.50]}
modalities:
  language: {}
  nod:
    p_nod: 0.5         # half the steps after a question carry a nod or a shake
    reliability: 0.9   # and nine in ten of those are right for the person's reading
feedback:
  highlight: {}
