id: "S_narrow"
units: "mm"
body_cm:
  height: 155.0
  bust: 78.0
  waist: 60.0
  hip: 86.0
  yuki: 64.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1003
generator_version: "0.1.0"
