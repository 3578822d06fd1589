axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-paper.yaml
name: evaluate
policy: ../../train-fal/runs/0002_seed=2.h5
