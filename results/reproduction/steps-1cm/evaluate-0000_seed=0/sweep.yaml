axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-steps-1cm.yaml
name: evaluate
policy: ../train-fal/runs/0000_seed=0.h5
