name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  robot.gravity: [9.81, .nan]
