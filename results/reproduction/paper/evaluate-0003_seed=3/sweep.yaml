axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-paper.yaml
name: evaluate
policy: ../../train-fal/runs/0003_seed=3.h5
