axes:
  fal.fixed_floor_seed:
  - 1000000000
  - 1000000002
  - 1000000004
  - 1000000006
  - 1000000007
  - 1000000008
  - 1000000009
  - 1000000010
  - 1000000011
  - 1000000013
  seed:
  - 0
  - 1
  - 2
  - 3
  - 4
command: train-fal
experiment: ../../experiment-fixed.yaml
gait: ../../learn-gait/runs/0000_seed=0.h5
name: train-fal
