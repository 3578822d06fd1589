axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-paper.yaml
name: evaluate
policy: ../../train-fal/runs/0004_seed=4.h5
