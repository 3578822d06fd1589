name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  terrain.seed: {range: [0, 1000]}
  robot.gravity: {range: [1, 1001]}
