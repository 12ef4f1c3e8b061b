# YOLOv7 hyp.scratch.tiny: differs from p5 in lrf, cls, obj, translate, scale.
base: p5.yaml
hyp:
  lrf: 0.01
  cls: 0.5
  obj: 1.0
  translate: 0.1
  scale: 0.5
