axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-paper.yaml
name: evaluate
policy: ../../train-fal/runs/0001_seed=1.h5
