id: "LL_15AR"
units: "mm"
body_cm:
  height: 160.0
  bust: 92.0
  waist: 76.0
  hip: 99.0
  yuki: 66.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1008
generator_version: "0.1.0"
