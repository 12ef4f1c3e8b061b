# The cost of the distance-scale head in Abs.Err, seed by seed
# (docs/reproducing.md "Distance intervals"): Y7-D and Y7-D-U (Laplace,
# detached NLL) at the quickstart budget, seeds 1 and 2 (seed 0 is
# quickstart-intervals.yaml), on the same dataset:
#   omnidist ablate --config configs/ablations/quickstart-intervals-seeds.yaml
seed: 0
ablation:
  name: quickstart-intervals-seeds
  out: runs/ablation-quickstart-intervals-seeds
  dataset:
    path: datasets/quickstart-ulm
    synth: {preset: ulm, n: 300, seed: 0, imgsz: 320, perturb: 1}
  variants:
    - {name: Y7-D s1, folder: y7-d-s1, config: configs/experiments/quickstart.yaml, overrides: [seed=1]}
    - {name: Y7-D-U s1, folder: y7-d-u-s1, config: configs/experiments/quickstart.yaml,
       overrides: [seed=1, model.distance_uncertainty=laplace]}
    - {name: Y7-D s2, folder: y7-d-s2, config: configs/experiments/quickstart.yaml, overrides: [seed=2]}
    - {name: Y7-D-U s2, folder: y7-d-u-s2, config: configs/experiments/quickstart.yaml,
       overrides: [seed=2, model.distance_uncertainty=laplace]}
  eval: {split: test, shift_pp: [0], group_by: auto}
