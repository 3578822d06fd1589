name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  seed: [0, 1]
  terrain.seed: [5, 6]
