# yaml-language-server: $schema=../schemas/experiment.schema.json
# The passive compass gait of Goswami, Thuilot & Espiau, "Compass-like biped robot part I:
# stability and bifurcation of passive gaits", INRIA RR-2996 (1996): legs 1 m, leg mass 5 kg at
# 0.5 m from the hip, hip mass 10 kg, point feet, slope 3°, g = 9.8. Published period-one gait
# just after heel strike: θ1 = 0.2187, θ3 = −0.3234, θ̇1 = −1.0918, θ̇3 = −0.3772 (period 0.7347 s).
name: compass-gait
description: >-
  Goswami's passive compass gait on a 3° slope, expressed as the general walker with knees
  locked for good, no trunk, point feet and no actuators. Scuffing at mid-stance is ignored,
  as in the published model.
robot:
  trunk: {mass: 0.0, length: 0.1, inertia: 0.0}
  # each leg is one rigid 1 m link: a massless thigh and the whole 5 kg on the shin at the knee
  thigh: {mass: 0.0, length: 0.5, inertia: 0.0}
  shin: {mass: 5.0, length: 0.5, inertia: 0.0, com: 0.0}
  foot: {mass: 0.0, radius: 0.0}
  hip_mass: 10.0
  gravity: 9.8
  knee: locked
actuators: {hip_damping: 0.0, knee_damping: 0.0}
contact: {friction: 0.8, scuff: ignore}
terrain: {kind: flat, slope: 0.05236}
simulation: {steps: 10}
initial:
  theta1: 0.2187
  theta3: -0.3234
  theta1_dot: -1.0918
  theta3_dot: -0.3772
actions:
  phase1: [0, 0, 0, 0, 0, 0]
  phase2: [0, 0, 0, 0, 0, 0]
  phase3: [0, 0, 0, 0, 0, 0]
