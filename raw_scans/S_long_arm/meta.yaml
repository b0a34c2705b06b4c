id: "S_long_arm"
units: "mm"
body_cm:
  height: 153.0
  bust: 80.0
  waist: 61.0
  hip: 89.0
  yuki: 66.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1011
generator_version: "0.1.0"
