# yaml-language-server: $schema=../schemas/experiment.schema.json
# The passive kneed walker with point feet of V. F. Hsu Chen, "Passive Dynamic Walking with
# Knees: A Point Foot Model", M.Eng. thesis, MIT (2007, advisor R. Tedrake), Table 3.1 and
# sec. 3.3: point masses m_H = 0.5 kg at the hip, m_t = 0.5 kg on the thigh 0.325 m below the
# hip, m_s = 0.05 kg on the shank 0.125 m below the knee; thigh and shank 0.5 m; slope
# γ = 0.0504 rad. Published gait just after heel strike (angles from the vertical):
# q1 = 0.1877, q2 = q3 = −0.2884, q̇1 = −1.1014, q̇2 = q̇3 = −0.0399; locally stable.
# g is not printed there; the thesis's energy plot implies SI gravity, so 9.81.
name: kneed-walker
description: >-
  Hsu Chen's (2007) passive point-foot kneed walker on a 0.0504 rad slope: the general walker
  with no trunk, point feet, working knees and no actuators. Scuffing is ignored, as in the
  thesis (its point foot grazes the ground as the knee unlocks).
robot:
  trunk: {mass: 0.0, length: 0.1, inertia: 0.0}
  thigh: {mass: 0.5, length: 0.5, inertia: 0.0, com: 0.325}
  shin: {mass: 0.05, length: 0.5, inertia: 0.0, com: 0.125}
  foot: {mass: 0.0, radius: 0.0}
  hip_mass: 0.5
  gravity: 9.81
  knee: working
actuators: {hip_damping: 0.0, knee_damping: 0.0}
contact: {friction: 0.8, scuff: ignore, knee_cap: hold}
terrain: {kind: flat, slope: 0.0504}
simulation: {steps: 10}
initial:
  theta1: 0.1877
  theta3: -0.2884
  theta1_dot: -1.1014
  theta3_dot: -0.0399
actions:
  phase1: [0, 0, 0, 0, 0, 0]
  phase2: [0, 0, 0, 0, 0, 0]
  phase3: [0, 0, 0, 0, 0, 0]
