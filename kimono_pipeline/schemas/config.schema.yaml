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
  clean:
    type: object
    properties:
      mannequin_colors:
        type: array
        items: {type: array, items: {type: number, minimum: 0, maximum: 1}, minItems: 3, maxItems: 3}
      color_tolerance: {type: number, minimum: 0}
      min_component_fraction: {type: number, minimum: 0, maximum: 1}
      max_hole_edges: {type: integer, minimum: 0}
      far_distance: {type: number, exclusiveMinimum: 0}
      min_up_ratio: {type: number, minimum: 0}
      min_up_margin: {type: number, minimum: 0}
      max_wall_tilt_deg: {type: number, minimum: 0, maximum: 90}
      floor_bin: {type: number, exclusiveMinimum: 0}
      floor_min_area: {type: number, minimum: 0}
      floor_distance: {type: number, minimum: 0}
      max_floor_planes: {type: integer, minimum: 0}
      hem_wall_distance: {type: number, exclusiveMinimum: 0}
      hem_sectors: {type: integer, minimum: 1}
      hem_bin: {type: number, exclusiveMinimum: 0}
      hem_coverage: {type: number, minimum: 0, maximum: 1}
      stand_margin: {type: number}
      neck_slab: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
      neck_radius: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
      neck_fit_share: {type: number, minimum: 0, maximum: 1}
      neck_margin: {type: number, minimum: 0}
      neck_collar_gap: {type: number, minimum: 0}
      hand_fit_tol: {type: number, exclusiveMinimum: 0}
      hand_bump: {type: number, minimum: 0}
      hand_margin: {type: number}
      form_distance: {type: number, exclusiveMinimum: 0}
      form_min_fitness: {type: number, minimum: 0, maximum: 1}
      form_max_rmse: {type: number, exclusiveMinimum: 0}
    additionalProperties: false
  register:
    type: object
    properties:
      voxel: {type: number, exclusiveMinimum: 0}
      yaw_hypotheses: {type: integer, minimum: 1}
      max_corr: {type: number, exclusiveMinimum: 0}
      fine_corr: {type: number, exclusiveMinimum: 0}
      tukey_k: {type: number, exclusiveMinimum: 0}
      hem_band: {type: number, exclusiveMinimum: 0}
      mirror_radius: {type: number, exclusiveMinimum: 0}
      min_fitness: {type: number, minimum: 0, maximum: 1}
      max_rmse: {type: number, exclusiveMinimum: 0}
      max_tilt_deg: {type: number, exclusiveMinimum: 0, maximum: 180}
      min_up_ratio: {type: number, minimum: 1}
      min_up_margin: {type: number, minimum: 1}
    additionalProperties: false
  correspond:
    type: object
    properties:
      stiffness: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1}
      reject: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1}
      iterations: {type: integer, minimum: 1}
      landmark_openings:
        type: array
        items: {enum: [hem, fold, neck, cuff_L, cuff_R, underarm_L, underarm_R]}
        contains: {const: hem}
      max_surface_distance: {type: number, exclusiveMinimum: 0}
      min_coverage: {type: number, minimum: 0, maximum: 1}
      boundary_margin: {type: number, minimum: 0}
      opening_margins:
        type: object
        propertyNames: {enum: [hem, fold, neck, cuff_L, cuff_R, underarm_L, underarm_R]}
        additionalProperties: {type: number}
      landmark_normal: {type: number, minimum: 0, maximum: 1}
      sized_stretch: {type: boolean}
      widths: {type: boolean}
      held_dimensions:
        type: array
        items: {enum: [erikata_aki, katahaba, sodetsuke]}
        uniqueItems: true
    additionalProperties: false
  parts:
    type: object
    description: part name -> the garment pieces it holds (build_parts)
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
    additionalProperties:
      type: object
      properties:
        pieces:
          type: array
          minItems: 1
          uniqueItems: true
          items: {enum: [migoro_L, migoro_R, sode_L, sode_R, okumi_L, okumi_R, eri, tomoeri]}
        layer: {enum: [any, upper, skirt]}
        measurements:
          type: array
          minItems: 1
          uniqueItems: true
          items: {enum: [height, bust, waist, hip, yuki]}
        dimensions:
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: string}
      required: [pieces, measurements, dimensions]
      additionalProperties: false
  library:
    type: object
    properties:
      accept:
        type: object
        properties:
          max_surface_distance: {type: number, exclusiveMinimum: 0}
          dimensions: {type: array, items: {type: string}, uniqueItems: true}
          max_dimension_deviation: {type: number, exclusiveMinimum: 0, maximum: 1}
        required: [max_surface_distance, dimensions, max_dimension_deviation]
        additionalProperties: false
    required: [accept]
    additionalProperties: false
  fit:
    type: object
    properties:
      lambda:
        type: object
        additionalProperties: {type: number, minimum: 0}
      bounds: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
      prior_weight: {type: number, minimum: 0}
      extrapolation_limit: {type: number, minimum: 0, maximum: 1}
    required: [lambda, bounds, prior_weight, extrapolation_limit]
    additionalProperties: false
  texture:
    type: object
    properties:
      method: {enum: [global, local]}
      pattern: {enum: [check, yagasuri, asanoha, seigaiha]}
      px_per_cm: {type: number, exclusiveMinimum: 0, maximum: 200}
      render_px_per_cm: {type: number, exclusiveMinimum: 0, maximum: 20}
      render_patterns:
        type: array
        minItems: 1
        items: {enum: [check, yagasuri, asanoha, seigaiha]}
      cloth:
        type: object
        properties:
          enabled: {type: boolean}
          pull: {type: number, exclusiveMinimum: 0}
          pinned_pull: {type: number, minimum: 0}
          rounds: {type: integer, minimum: 1, maximum: 100}
          iterations: {type: integer, minimum: 1, maximum: 100}
          pinned_weight: {type: number, minimum: 0}
        required: [enabled, pull, pinned_pull, rounds, iterations, pinned_weight]
        additionalProperties: false
    required: [method, pattern, px_per_cm, render_px_per_cm, render_patterns]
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
required: [manifest, template, base_scan, sizing, clean, register, correspond, parts, library, fit, texture, bodies]
additionalProperties: false
