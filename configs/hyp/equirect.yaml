# Equirectangular training (the paper's Y7-D-Eq): flips and colour only, plus
# the azimuth roll that is a rotation of the underlying fisheye.
hyp:
  rotate: 0.0
  roll: 0.5
  fliplr: 0.5
  flipud: 0.0
  degrees: 0.0
  translate: 0.0
  scale: 0.0
  shear: 0.0
  perspective: 0.0
  mosaic: 0.0
