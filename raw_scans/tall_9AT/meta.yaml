id: "tall_9AT"
units: "mm"
body_cm:
  height: 168.0
  bust: 85.0
  waist: 66.0
  hip: 93.0
  yuki: 69.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1010
generator_version: "0.1.0"
