id: "base_9AR"
units: "mm"
dress_form: "dress_form"
body_cm:
  height: 158.0
  bust: 83.0
  waist: 64.0
  hip: 91.0
  yuki: 65.0
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  noise_mm: 1.0
  poisson_depth: 8
  seed: 1000
generator_version: "0.1.0"
