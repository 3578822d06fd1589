name: paper-flat
description: 'Quasi-passive walker of "A Reinforcement Learning Based Dynamic Walking
  Control": trunk on the legs'' bisector, kneed legs with 0.2 m curved feet, MACCEPA
  hips and knees (b = 0.1), Table I parameters, flat floor, hand-set per-phase actions.'
robot:
  trunk:
    mass: 0.5
    length: 0.35
    inertia: 0.005
  thigh:
    mass: 0.5
    length: 0.3
    inertia: 0.004
  shin:
    mass: 0.5
    length: 0.3
    inertia: 0.004
  foot:
    mass: 0.1
    radius: 0.2
    half_angle: 0.6
  gravity: 9.81
  knee: working
actuators:
  hip_damping: 0.1
  knee_damping: 0.1
contact:
  friction: 0.8
  scuff: fail
  knee_cap: hold
terrain:
  kind: flat
simulation:
  steps: 15
initial:
  theta1: 0.345
  theta3: -0.345
  theta1_dot: -1.56
  theta3_dot: -1.47
  stance_leg: 0
actions:
  phase1:
  - 7.7
  - 7.7
  - 0.54
  - 0.33
  - -0.33
  - -0.51
  phase2:
  - 9.54
  - 9.54
  - 0.0
  - 0.17
  - -0.17
  - -0.34
  phase3:
  - 3.19
  - 3.19
  - 0.0
  - -0.12
  - 0.12
  - 0.0
learn_gait:
  trials: 10000
fal:
  trials: 100
  variant: focused
  inputs: state_and_foothold
  kind: steps
  low: -0.04
  high: 0.02
evaluate:
  terrains: 50
  ranges:
  - - steps
    - -0.04
    - 0.02
analyze: {}
