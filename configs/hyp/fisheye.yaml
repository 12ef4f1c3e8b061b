# Fisheye-safe augmentation (the paper): rotation about the principal point and
# flips on; scale, shear, translate, perspective and mosaic off, since they
# break the fisheye geometry that the distance depends on.
hyp:
  rotate: 180.0
  fliplr: 0.5
  flipud: 0.5
  degrees: 0.0
  translate: 0.0
  scale: 0.0
  shear: 0.0
  perspective: 0.0
  mosaic: 0.0
