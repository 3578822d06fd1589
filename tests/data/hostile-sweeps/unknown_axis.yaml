name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  robot.colour: [red, blue]
