id: "short_wide"
units: "mm"
body_cm:
  height: 152.0
  bust: 90.0
  waist: 74.0
  hip: 97.0
  yuki: 62.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1004
generator_version: "0.1.0"
