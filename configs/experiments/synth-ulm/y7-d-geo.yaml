# Y7-D-Geo: the distance head as a correction on the foot-point prior through
# the nominal calibration (model.distance_head: geometric_prior, docs/model.md);
# same L1 loss and 1/3 weight as Y7-D.
base: base.yaml
name: synth-ulm-y7-d-geo
model:
  distance_head: geometric_prior
hyp:
  dist_fraction: 0.3333333333333333
