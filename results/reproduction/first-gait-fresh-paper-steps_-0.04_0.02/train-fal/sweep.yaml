axes:
  seed:
  - 0
  - 1
  - 2
  - 3
  - 4
command: train-fal
experiment: ../../experiment-first-gait-fresh-paper-steps_-0.04_0.02.yaml
gait: ../../learn-gait/runs/0000_seed=0.h5
name: train-fal
