axes:
  seed:
  - 0
  - 1
  - 2
  - 3
  - 4
command: train-fal
experiment: ../../experiment-robust-gait-fresh-perceptive-steps_-0.04_0.02.yaml
gait: ../../learn-gait/runs/0002_seed=2.h5
name: train-fal
