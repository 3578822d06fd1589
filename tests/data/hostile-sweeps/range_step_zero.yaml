name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  robot.gravity: {range: [0, 1, 0]}
