id: "dress_form"
units: "mm"
up: "+y"
scanner:
  kind: "virtual (kimono_pipeline.scanner)"
  views: 16
  seed: 2000
notes: "the bare dress form of base_9AR's set-up, scanned without the kimono"
generator_version: "0.1.0"
