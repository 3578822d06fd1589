name: s
experiment: no-such-experiment.yaml
command: simulate
axes:
  seed: [0]
