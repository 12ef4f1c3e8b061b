# Distance intervals at the quickstart budget (docs/reproducing.md "Distance
# intervals"): the quickstart's Y7-D against the same model with the
# distance-scale head (model.distance_uncertainty), trained with the two loss
# modes (hyp.dist_nll: detached, beta) and both families, each calibrated on
# val when its training ends and scored on test:
#   omnidist ablate --config configs/ablations/quickstart-intervals.yaml
seed: 0
ablation:
  name: quickstart-intervals
  out: runs/ablation-quickstart-intervals
  dataset:
    path: datasets/quickstart-ulm
    synth: {preset: ulm, n: 300, seed: 0, imgsz: 320, perturb: 1}
  train_overrides: [seed=0]
  variants:
    - {name: Y7-D, folder: y7-d, config: configs/experiments/quickstart.yaml}
    - {name: "Y7-D-U (Laplace)", folder: y7-d-u, config: configs/experiments/quickstart.yaml,
       overrides: [model.distance_uncertainty=laplace]}
    - {name: "Y7-D-U (Laplace, beta-NLL)", folder: y7-d-u-beta, config: configs/experiments/quickstart.yaml,
       overrides: [model.distance_uncertainty=laplace, hyp.dist_nll=beta]}
    - {name: "Y7-D-U (Normal)", folder: y7-d-u-normal, config: configs/experiments/quickstart.yaml,
       overrides: [model.distance_uncertainty=gaussian]}
  eval: {split: test, shift_pp: [0], group_by: auto}
