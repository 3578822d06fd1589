name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  robot.gravity: {range: [.nan, 10, 1]}
