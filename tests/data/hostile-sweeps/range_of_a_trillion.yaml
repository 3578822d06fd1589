name: s
experiment: ../../../experiments/paper-flat.yaml
command: simulate
axes:
  terrain.seed: {range: [0, 1000000000000]}
