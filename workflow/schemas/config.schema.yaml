$schema: "https://json-schema.org/draft/2020-12/schema"
description: config.yaml of the kimono pipeline (lengths in cm)
type: object
properties:
  manifest: {type: string, description: path of the scan sheet}
  template: {type: string, description: directory of the base template}
  base_scan: {type: string, description: id of the manifest row that is the base shape}
  sizing:
    type: object
    properties:
      bolt_width: {type: number, minimum: 30, maximum: 60}
      formulas:
        type: object
        additionalProperties: {type: string}
    additionalProperties: false
  bodies:
    type: array
    minItems: 1
    items:
      type: object
      properties:
        name: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}
        height: {type: number}
        bust: {type: number}
        waist: {type: number}
        hip: {type: number}
        yuki: {type: number}
        neck: {type: number}
      required: [name, height, bust, waist, hip]
      additionalProperties: false
required: [manifest, template, base_scan, sizing, bodies]
additionalProperties: false
