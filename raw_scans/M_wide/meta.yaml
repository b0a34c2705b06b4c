id: "M_wide"
units: "mm"
body_cm:
  height: 158.0
  bust: 88.0
  waist: 70.0
  hip: 96.0
  yuki: 65.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1006
generator_version: "0.1.0"
