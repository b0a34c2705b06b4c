$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  A scan directory's meta.yaml: what the pipeline needs to read the scan (its unit, its
  up axis, its mesh file, the bare dress form of its set-up) and the body the kimono was
  tailored for (cm). Free-form notes go under scanner or notes.
type: object
properties:
  id:
    type: string
    description: the scan's id (its directory name); for people
  units:
    enum: [mm, cm, m]
    description: the unit of the mesh file's coordinates; without it the unit is told from the scan's size
  up:
    enum: ["+x", "-x", "+y", "-y", "+z", "-z"]
    description: the file's axis that points up (photogrammetry often writes +z); without it it is found from the scan
  file:
    type: string
    pattern: "^[^/\\\\]+\\.([Pp][Ll][Yy]|[Oo][Bb][Jj]|[Gg][Ll][Bb]|[Gg][Ll][Tt][Ff]|[Ss][Tt][Ll])$"
    description: the mesh file in this directory, when it is not the one scan.<ply|obj|glb|gltf|stl>
  dress_form:
    type: string
    minLength: 1
    description: a directory, relative to this one, holding a scan of the bare dress form of the set-up
  body_cm:
    type: object
    description: >-
      the body the kimono was tailored for, cm (the sizing checks the ranges and the
      bolt, naming the limit)
    properties:
      height: {type: number}
      bust: {type: number}
      waist: {type: number}
      hip: {type: number}
      yuki: {type: number}
      neck: {type: number}
    required: [height, bust, waist, hip]
    additionalProperties: false
  scanner:
    type: object
    description: the scanner and its settings, for people (any keys)
  generator_version:
    type: string
  notes:
    type: string
additionalProperties: false
