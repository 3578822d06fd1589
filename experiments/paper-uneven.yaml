# yaml-language-server: $schema=../schemas/experiment.schema.json
# The paper's robot on the uneven floor of section IV.B: each foothold's height changes from
# the last one's by d in [-4, +2] cm (terrain kind `steps`, MODEL.md's reading of the paper).
# Open loop, the hand-set gait of paper-flat.yaml soon falls here; train-fal is what it needs.
name: paper-uneven
description: >-
  Quasi-passive walker of "A Reinforcement Learning Based Dynamic Walking Control": trunk on
  the legs' bisector, kneed legs with 0.2 m curved feet, MACCEPA hips and knees (b = 0.1),
  Table I parameters, foothold height changes drawn uniformly from [-0.04, +0.02] m, open
  loop.
robot:
  trunk: {mass: 0.5, length: 0.35, inertia: 0.005}
  thigh: {mass: 0.5, length: 0.3, inertia: 0.004}
  shin: {mass: 0.5, length: 0.3, inertia: 0.004}
  foot: {mass: 0.1, radius: 0.2, half_angle: 0.6}
  gravity: 9.81
  knee: working
actuators: {hip_damping: 0.1, knee_damping: 0.1}
contact: {friction: 0.8, scuff: fail, knee_cap: hold}
terrain: {kind: steps, low: -0.04, high: 0.02, seed: 1}
# the paper's FAL, exactly (the reproduction's paper rows); the default variant is 'focused'
fal: {variant: paper}
simulation: {steps: 15}
initial:
  theta1: 0.345
  theta3: -0.345
  theta1_dot: -1.56
  theta3_dot: -1.47
  stance_leg: 0
actions:
  #        k1    k3    k4    φ̄1     φ̄3    φ̄4
  phase1: [7.7,  7.7,  0.54, 0.33, -0.33, -0.51]
  phase2: [9.54, 9.54, 0.0,  0.17, -0.17, -0.34]
  phase3: [3.19, 3.19, 0.0, -0.12,  0.12,  0.0]
