name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  simulation.steps: [10, 1000000000]
