# Y7-D-Geo with polar inputs (model.prior_polar, docs/model.md "Polar inputs"):
# the correction also sees the foot point's radius and angle about the
# principal point. Measured in the generalization study (docs/reproducing.md).
base: y7-d-geo.yaml
name: synth-ulm-y7-d-geo-polar
model:
  prior_polar: true
