$schema: "https://json-schema.org/draft/2020-12/schema"
description: one row of raw_scans/manifest.tsv (one scanned size); body measurements in cm
type: object
properties:
  id:
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"
    description: scan directory name under raw_scans/
  role:
    type: string
    enum: [base, target]
  height: {type: number, minimum: 135, maximum: 185}
  bust: {type: number, minimum: 65, maximum: 130}
  waist: {type: number, minimum: 50, maximum: 120}
  hip: {type: number, minimum: 75, maximum: 130}
  yuki: {type: number, minimum: 50, maximum: 80}
  source: {type: string, minLength: 1}
required: [id, role, height, bust, waist, hip, yuki, source]
additionalProperties: false
