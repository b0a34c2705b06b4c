# The small dataset of the workflow's tests (snakemake-workflows' .test/ convention):
# config.yaml but for its manifest (four of the shipped raw_scans, one of them as
# photogrammetry writes it, linked from raw_scans/ beside it) and two bodies inside
# their range. Run from the repository:
#   snakemake --cores 2 --directory .test
# Paths are relative to this directory. tests/test_workflow.py checks that nothing
# else differs from ../config.yaml.
manifest: raw_scans/manifest.tsv
template: raw_scans/template
base_scan: base_9AR

# the sizing formulas (docs/tailoring.md 2.6), used by every rule that sizes a body
sizing:
  bolt_width: 37.88          # 1尺 narrow bolt (反物); above 38.5 a body is flagged wide_bolt
  formulas: {}               # alternatives per dimension, e.g. {kitake: ratio_080, sodetake: ratio_03}; the choices: docs/tailoring.md 2

# clean_scan: the dress form's parts are known colours of the scanning set-up
clean:
  mannequin_colors: [[0.86, 0.76, 0.66], [0.18, 0.18, 0.2]]   # RGB in [0, 1]: skin, stand
  color_tolerance: 0.06          # a vertex this close to one of them is removed
  min_component_fraction: 0.02   # smaller components (of the largest one's faces) are fragments
  max_hole_edges: 30             # close holes smaller than any garment opening

# register_scan: similarity into the template frame (scale = unit only), cm
register:
  voxel: 1.5                 # ICP sampling
  yaw_hypotheses: 12         # starting angles around the vertical axis
  max_corr: 6.0              # coarse ICP correspondence distance
  fine_corr: 2.0             # fine ICP correspondence distance
  tukey_k: 1.0               # robust ICP's Tukey loss
  min_fitness: 0.6           # below: the job fails and says why
  max_rmse: 1.2              # inlier RMSE above: the job fails and says why
  max_tilt_deg: 20.0         # the kimono hangs plumb: a larger tilt is a scan on its side (set up: in meta.yaml)
  min_up_ratio: 1.8          # without up: in meta.yaml, the sleeves/skirt width ratio that tells the up axis
  min_up_margin: 1.5         # ... and how far it must beat the next axis

# correspond_scan: the base template deformed onto each registered scan, cm
# (the correspondence's settings class, CorrespondSettings, has the rest of the knobs)
correspond:
  stiffness: [300, 100, 30, 10, 3]  # as-rigid-as-possible weight per level, stiff to soft
  reject: [3.0, 3.0, 2.5, 2.0, 1.5]  # far-match distance per level
  iterations: 6                      # per level
  landmark_openings: [hem, fold, neck, cuff_L, cuff_R, underarm_L, underarm_R]
  max_surface_distance: 0.5          # mean of the scan from the fit; above: the job fails (not this garment)
  min_coverage: 0.6                  # share of the template within 1 cm of the scan; below: too little scanned
  boundary_margin: 0.1               # the scanner's open edges end this short of the cloth's edge
  opening_margins: {hem: 0.0, fold: 0.15}  # ... but the hem's runs on past it, the fold's falls shorter
  landmark_normal: 0.0               # the openings' pull off the surface (a scanned edge curls in): 0-1
  # the pieces' stretch from the sizing of each scan's manifest body: right when the
  # kimono was cut to the sizing formulas (the shipped scans are); false for a tailor
  # who strayed from them (the stretch is then measured on the fit, and the widths
  # and held lines below are off too)
  sized_stretch: true
  # the same sizing, face by face: the body panels' widths across the bolt (the back
  # neckline keeps its width in every size, the sides take the change)
  widths: true
  # ... and lines the scan's surface does not show, held at the sizing's length:
  # the back neckline, the shoulder fold out to the armhole seam, the armhole seam
  held_dimensions: [erikata_aki, katahaba, sodetsuke]

# build_parts: which garment pieces each part holds, the body measurements that
# drive it (docs/published_method.md, Step 2) and the dimensions it carries. The
# skirt layer is the part of the body pieces under the ohashori fold, down to the hem.
parts:
  upper_body:
    pieces: [migoro_L, migoro_R, okumi_L, okumi_R]
    layer: upper
    measurements: [height, bust, yuki]
    dimensions: [kitake, katahaba, yuki, dakihaba, miyatsuguchi]
  lower_body:
    pieces: [migoro_L, migoro_R, okumi_L, okumi_R]
    layer: skirt
    measurements: [height, hip, waist]
    dimensions: [kitake, maehaba, ushirohaba, okumihaba]
  sleeves:
    pieces: [sode_L, sode_R]
    measurements: [height, yuki, bust]
    dimensions: [yuki, sodehaba, sodetake, sodetsuke, sodeguchi]
  collar:
    pieces: [eri, tomoeri]
    measurements: [height, bust, yuki]
    # the collar lies over the neck end of the lines that start at the centre back
    dimensions: [erihaba, erikata_aki, kurikoshi, kitake, katahaba, yuki, dakihaba]

# measure_scan: a corresponded scan goes into the library only when it is close
# to its scan and its large dimensions agree with the sizing formulas applied to
# its manifest row (a scan filed under another body fails here, naming itself)
library:
  accept:
    max_surface_distance: 0.15       # cm, mean distance of the scan from its corresponded template
    dimensions: [kitake, yuki, sodetake, maehaba, ushirohaba]
    max_dimension_deviation: 0.06    # relative

# fit_body: blend weights per part minimising the weighted L1 of the relative
# dimension residuals (lambda per dimension), pulled toward a regression of the
# library on the parts' measurements (prior_weight: mean squared vertex motion,
# cm^2), then the smoothest correction that meets every dimension exactly
fit:
  lambda: {kitake: 1.0, maehaba: 1.0, ushirohaba: 0.5, okumihaba: 0.5, dakihaba: 0.5, yuki: 0.5,
           katahaba: 0.5, sodehaba: 0.5, sodetake: 0.5, sodetsuke: 0.5, sodeguchi: 0.5,
           miyatsuguchi: 0.5, erihaba: 0.5, erikata_aki: 0.5}
  bounds: [-1.0, 2.0]        # of every blend weight
  prior_weight: 1.0
  extrapolation_limit: 0.05   # relative: a body up to 5 % outside the scanned range is fitted and flagged

# correct_texture: the bolt UV of every fitted body (global: one least-squares solve
# of the published energies; local: the published propagation); the other method
# is run beside it for metrics.json. render_texture: headless images of both.
texture:
  method: global
  # then the fitted mesh and that UV relaxed toward cloth, which barely stretches:
  # pull toward the fit per cm^2 of cloth (the collar's pinned charts: pinned_pull),
  # rounds of a 3D and a UV step, iterations per step, and how firmly the pinned
  # charts keep their place in the layout
  cloth: {enabled: true, pull: 0.003, pinned_pull: 0.0003, rounds: 8, iterations: 2, pinned_weight: 0.01}
  pattern: asanoha          # check | yagasuri | asanoha | seigaiha
  px_per_cm: 40             # of the PNG repeat (bolt.png)
  render_px_per_cm: 3
  render_patterns: [check, asanoha]

# Bodies to fit (issue: fitting). Measurements of the wearer, cm.
bodies:
  - {name: S, height: 153, bust: 80, waist: 61, hip: 89, yuki: 63}
  - {name: tall, height: 167, bust: 84, waist: 65, hip: 92, yuki: 67}
