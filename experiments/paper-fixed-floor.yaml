# yaml-language-server: $schema=../schemas/experiment.schema.json
# The paper's robot on one fixed floor of the paper's kind (`steps`, d in [-4, +2] cm), learned
# over and over by FAL's focused variant: the setting of the paper's Fig. 9 and of its claim
# that walking is learned within 100 trials.
name: paper-fixed-floor
description: >-
  Quasi-passive walker of "A Reinforcement Learning Based Dynamic Walking Control": trunk on
  the legs' bisector, kneed legs with 0.2 m curved feet, MACCEPA hips and knees (b = 0.1),
  Table I parameters; one fixed floor whose foothold height changes are drawn uniformly
  from [-0.04, +0.02] m, learned over and over by FAL's focused variant.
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
# one fixed floor learned over and over (the paper's Fig. 9), by the focused learner (the
# default variant) with one rule base per step of the floor; train on another floor with
# --set fal.fixed_floor_seed=S (held-out floors are 1000000000 + i)
fal: {floors: fixed, fixed_floor_seed: 1000000000, rule_bases: per_phase_and_step}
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
