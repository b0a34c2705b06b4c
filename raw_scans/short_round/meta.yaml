id: "short_round"
units: "mm"
body_cm:
  height: 150.0
  bust: 86.0
  waist: 70.0
  hip: 94.0
  yuki: 62.0
scanner:
  kind: "virtual (kimono_pipeline.scanner), profile structured_light"
  views: 12
  noise_mm: 0.3
  poisson_depth: 9
  seed: 1014
generator_version: "0.1.0"
