id: "tall_slim"
units: "mm"
body_cm:
  height: 166.0
  bust: 80.0
  waist: 62.0
  hip: 88.0
  yuki: 68.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1009
generator_version: "0.1.0"
