id: "L_short_arm"
units: "mm"
body_cm:
  height: 160.0
  bust: 86.0
  waist: 67.0
  hip: 93.0
  yuki: 63.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1012
generator_version: "0.1.0"
