name: /tmp/pdwctl-escaped
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  robot.gravity: [9.81]
