id: "mid_tall"
units: "m"
file: "scan.obj"
body_cm:
  height: 163.0
  bust: 84.0
  waist: 65.0
  hip: 92.0
  yuki: 67.0
scanner:
  kind: "virtual (kimono_pipeline.scanner), profile photogrammetry"
  views: 16
  noise_mm: 1.5
  poisson_depth: 8
  seed: 1013
generator_version: "0.1.0"
