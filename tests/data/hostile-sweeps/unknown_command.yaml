name: s
experiment: ../../../experiments/paper-flat.yaml
command: fly
axes:
  seed: [0]
