"""Put a registered scan into vertex correspondence with the base template.

The template (its topology, cm, template frame) is deformed onto the scan so
that each template vertex lands where it belongs on the garment. Closest points
alone let the surface slide (research/correspondence_spike.md: 22-28 mm with
any closest-point method), so the garment's own openings anchor it:

1. **Openings.** The template's boundary loops are named by the parts they
   border (hem, ohashori fold edge, neckline, the two cuffs, the two openings
   under the arms: 身八つ口 + 振り). The scan's boundary is smoothed and each
   segment labelled with the nearest opening, or none (a hole). A scan loop may
   so serve several openings (a hole that reached the fold edge) and an opening
   may be seen only in part (a narrow gap the reconstruction closed).
2. **Affine start**: the template is fitted by an affine to the labelled
   boundary (closest points, relabelled twice as it gets closer).
3. **ASAP fit** of the scan surface. The rest shape is the template with a
   stretch along and across the bolt per part (a kimono of another size is
   made of the same rectangles, longer or wider): for the sleeves, the okumi,
   the skirt and the widths of the collar and the upper body, the ratio of the
   scan's tailoring dimensions (the sizing of the body it was tailored for) to
   the template's (:data:`SIZED_STRETCH`); for the rest, or without a body,
   measured on the current fit. Along the upper body and the sleeves, the
   rows the tailoring puts at a known depth below the fold
   (:func:`key_row_depths`) share that length out between them;
   the ASAP term's per-face scale beyond it is clamped (by default to none:
   an ARAP term), and along the openings, whose hemmed edges do not stretch,
   there is none; the cuffs and the openings
   under the arms, the same length in every size, keep the template's edge
   lengths. Matches are
   point-to-plane, rejected when far, when the normals disagree or when they
   fall on the scan's border; a scan -> template pull moves template edges out
   to where the scan continues. The opening loops are soft landmarks (closest
   point on their labelled scan boundary, moved out along the scan by the
   margin a scanned open edge falls short of the cloth's; they pull along the
   surface only, since a scanned edge curls in), except where the opening is
   narrower than the scanner resolves and at the back of the neckline, where
   the scan's edge is not the collar's. The sleeves' bottom folds
   and their sewn edges below the cuffs, which the scan loses, are pushed out
   to the scan's extreme beneath them (never in); their top folds are held at
   the scan's ridge. With the scan's dimensions,
   the centre back's 着丈 line is held at its length in the stiffest levels
   (the back slides along itself otherwise). Stiffness goes from stiff to soft; each
   level's system is solved by conjugate gradients preconditioned by a
   factorisation made once per level.

What this reaches against the generator's truth is printed by
``benchmarks/correspond_report.py``.

Units: cm, template frame, throughout (the input is ``register_scan``'s output).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .bolt import cutting_layout
from .measure import vertex_components
from .rows import KEY_ROW_PIECES, key_row_depths, key_row_knots, template_rows

log = logging.getLogger(__name__)

#: The openings used as landmarks (named by :func:`template_openings`).
OPENINGS = ("hem", "fold", "neck", "cuff_L", "cuff_R", "underarm_L", "underarm_R")

#: lines of the cloth a kimono's tailoring gives the length of, where the
#: scan's surface is smooth (:attr:`CorrespondSettings.held_dimensions`): the
#: line's length from the dimensions (cm), and the dimensions whose edge sets
#: are measured along it first and are not part of it. 衿肩あき: the back
#: neckline, a rounded scan edge; 肩幅 less 衿肩あき: the shoulder fold from
#: the neck slit's end to the armhole seam; 袖付: the armhole seam.
HELD_LINES = {
    "erikata_aki": (lambda d: d["erikata_aki"], ()),
    "katahaba": (lambda d: d["katahaba"] - d["erikata_aki"], ("erikata_aki",)),
    "sodetsuke": (lambda d: d["sodetsuke"], ()),
}

#: Stretch groups whose stretch the scan's tailoring dimensions give: a piece
#: of another size is the same rectangle cut to that size. Rows: part-name
#: prefix, group (None: any; "skirt": the hem's component, "band": the ohashori
#: band, "": the upper body above it), the dimensions across the
#: bolt (u) and along it (v; none: measured on the fit); the group's stretch is
#: the ratio of their sums, scan over template. The sleeve is sodehaba wide and
#: 2 x sodetake long, the okumi okumihaba wide and the body's length; the
#: skirt's panel is maehaba wide in front and ushirohaba at the back; the
#: collar is 2 x erihaba wide (its length follows the neckline); the upper
#: body is katahaba wide at the shoulder, where the sleeve is sewn on. The
#: upper body's length and the ohashori band change with several dimensions at
#: once, so their stretch is measured on the fit (the band's width from maehaba
#: and ushirohaba, like the skirt's, changed nothing: 2.60 / 5.99 mm).
#: 13 shipped scans, sleeves, okumi and skirt: 3.29 -> 2.81 mm mean, 7.24 ->
#: 6.92 p95 (sleeves and okumi alone: 3.17 / 7.05); with the measured stretch
#: clamped to 2 % or 5 % around these instead of set to them, 3.09 and 3.25
#: (the measured stretch follows the fit's own errors). The collar's width:
#: 2.81 -> 2.78 mm, 6.92 -> 6.89, erihaba's worst 10.8 -> 6.0 %; the upper
#: body's width (and no per-face scale, see ``scale_range``): 2.71 -> 2.60 mm,
#: 6.19 -> 5.99. This holds when the kimono was cut to the sizing formulas, as
#: the virtual tailor cuts them: with every dimension 1.5 % off (seeded
#: normal), 3.57 mm mean; 3 % off, 4.92 (measured stretch: 3.23);
#: ``CorrespondSettings.sized_stretch`` turns it off
SIZED_STRETCH = (
    ("sode", None, ("sodehaba",), ("sodetake",)),
    ("okumi", None, ("okumihaba",), ("mitake",)),
    ("migoro", "skirt", ("maehaba", "ushirohaba"), ("mitake",)),
    ("eri", None, ("erihaba",), ()),
    ("tomoeri", None, ("erihaba",), ()),
    ("migoro", "", ("katahaba",), ()),
)


class CorrespondError(ValueError):
    """The scan cannot be put into correspondence (e.g. an opening is missing)."""


@dataclass(frozen=True)
class CorrespondSettings:
    """Fit settings (lengths in cm)."""

    #: ASAP weight per level, stiff to soft. On the 11 shipped scans 300 -> 3
    #: gives 4.15 mm mean correspondence error, 100 -> 1 4.33 mm (the surface
    #: slides where the scan has no anchor); 1000 -> 10 was worse still (6.5
    #: against 4.6 mm, measured before the ohashori stretch groups).
    stiffness: tuple = (300.0, 100.0, 30.0, 10.0, 3.0)
    iterations: int = 6  # per level
    reject: tuple = (3.0, 3.0, 2.5, 2.0, 1.5)  # far-match distance per level
    normal_dot: float = 0.5  # template and scan normals must agree this much
    #: weight of the tangential part of a match (point-to-plane: 0): a closest
    #: point a little off the vertex pulls it along the surface, where nothing
    #: says it should go. With ``coverage`` 0.8, 13 shipped scans: 0.2 -> 0
    #: gave 2.28 -> 2.22 mm mean, 5.26 -> 5.19 p95, no scan worse (0.1: 2.25 /
    #: 5.22); M_long_arm's centre back stays 1.4 cm short above the fold
    tangential: float = 0.0
    landmark_weight: float = 10.0
    #: weight of the landmarks' pull along the fit's normal (1: the whole
    #: offset to the scan's edge; 0: along the surface only). A scanned open
    #: edge curls in: every opening loop came out 0.4-3.2 mm inside the true
    #: surface (medians on S_7AR, S_narrow, petite_7AP, M_long_arm: hem 1.4-1.9
    #: mm, the ohashori fold's edge 2.2-3.2, cuffs 1.0-2.0), and the dimensions
    #: ending on them short (前幅 -0.55 %, 袖付 -0.57 % mean). The edge
    #: says where the cloth ends along the surface; the surface beside it how
    #: far out it lies. 13 shipped scans, mean / p95, dimensions mean / max:
    #: 1 -> 0: 1.89 / 4.67 mm, 0.50 / 3.62 % -> 1.89 / 4.66 mm, 0.46 / 3.53 %
    #: (hem 0.6-0.7 mm inside, fold 1.0-1.4; 0.5: 1.88 / 4.67 mm, 0.49 / 3.59 %)
    landmark_normal: float = 0.0
    landmark_openings: tuple = OPENINGS
    part_stretch_range: tuple = (0.8, 1.25)  # u/v stretch of a part the ASAP rest allows (needs uv)
    #: cm, template frame: where the ohashori's outer layer meets the bodice on
    #: the base template; faces below it are stretch groups of their own
    #: (4.57 -> 4.35 mm on 11 scans)
    ohashori_band_top: float = 100.5
    #: cm: narrower parts of an opening count as closed in a scan. The scanner's
    #: reconstruction is trimmed 0.5 cm from its samples, so a gap under about
    #: 1 cm closes; S_7AR, M_long_arm and LL_15AR keep the cuffs open where the
    #: true gap is 0.7-1.0 cm or more. 1.5 -> 1.2 on the 13 scans: 3.60 -> 3.52 mm mean,
    #: 8.06 -> 7.81 p95 (1.0: 3.54 / 7.96, the fit's gaps are not exact)
    merge_gap: float = 1.2
    damping: float = 0.01  # pull of every vertex to where it is
    cg_rtol: float = 1e-6
    cg_maxiter: int = 200
    #: weight of the scan -> template pull. It pulls along the surface too,
    #: where the scan is sampled more densely, but a weaker pull does not make
    #: a better library: 0.8 -> 0.4 (point-to-plane, with the sleeves' sewn
    #: edges) gave 2.22 -> 2.14 mm mean correspondence error on the 13 shipped
    #: scans, 5.18 -> 5.10 p95, but the fit's leave-one-out error went 3.99 ->
    #: 4.02 mm mean and the fresh bodies' 2.46 -> 2.49 (benchmarks/fit_report.py)
    coverage: float = 0.8
    coverage_points: float = 2.0  # scan points per vertex that make the pull fully trusted
    coverage_samples_per_vertex: int = 2  # scan points used per template vertex
    #: per-face scale the ASAP term allows beyond the rest's stretch. None (an
    #: ARAP term) since the sizing gives the pieces' stretch; 13 shipped scans,
    #: mean / p95: (0.85, 1.2) 2.78 / 6.89 mm, (0.95, 1.05) 2.77 / 6.89, none
    #: 2.71 / 6.19 (a per-face scale follows the fit's errors, as the measured
    #: stretch does)
    scale_range: tuple = (1.0, 1.0)
    #: ... and on faces with a vertex on an opening: the edge of an opening is
    #: hemmed and keeps its part's stretch (13 shipped scans, with whole sleeves
    #: and scale_range (0.85, 1.2): 3.65 -> 3.60 mm mean, 8.18 -> 8.06 p95)
    opening_scale_range: tuple = (1.0, 1.0)
    loop_smoothing: float = 0.5  # cm, Gaussian along a scan loop
    #: cm: a scan's open edge ends short of the cloth's edge (the reconstruction
    #: is trimmed back to its samples, which thin out where the cloth turns away
    #: at its edge), so the openings' landmarks lie this far out from it along
    #: the scan. On base_9AR, its truth the template, the true hem lies 1.3 mm
    #: below the scan's edge and the ohashori fold's edge 1.7 mm, and the whole
    #: skirt came out 1.2-1.4 mm high in every scan. 13 shipped scans, mean
    #: (worst scan) / p95 correspondence error: 0 -> 0.05, 0.1, 0.15, 0.2:
    #: 2.21 (3.04) / 5.12 -> 2.08 (2.91) / 5.07, 2.01 (2.72) / 5.07, 2.01 (2.73)
    #: / 5.07, 2.11 (2.88) / 5.11 mm (measured on scans whose colours lay
    #: 2.5-3 mm off along each axis: the dress form's colour cut ate into the
    #: hem, its scanned edge 4-5 mm high at the centre back and front)
    boundary_margin: float = 0.1
    #: (opening, cm) pairs (or a mapping): openings whose scanned edge lies
    #: otherwise than ``boundary_margin`` says. On the scans whose colours are
    #: the range samples' (:func:`kimono_pipeline.scanner._sample_colors`) the
    #: hem's scanned edge lies 0.2-1 mm below the true hem (the reconstruction
    #: runs on past its last samples), the ohashori fold's edge, where the
    #: cloth turns away from the views, 1-2 mm above it at the sides and 2.5-5
    #: at the centre back and front (base_9AR, S_7AR, L_11AR, M_long_arm).
    #: 13 shipped scans, mean / p95, dimensions mean / max, scans over 1 %
    #: max: one margin of 0.1: 2.01 / 4.59 mm, 0.41 / 3.43 %, 7; 0.05: 1.89 /
    #: 4.58, 0.41 / 3.59 %, 8; 0: 1.84 / 4.58, 0.41 / 3.72 %, 9; hem 0 and fold
    #: 0.15 with the rest at 0.1: 1.87 / 4.59, 0.41 / 3.43 %, 7 (the rest at
    #: 0.05: 1.85 / 4.56, 0.41 / 3.54 %, 8; at 0: 1.83 / 4.54, 0.41 / 3.67 %, 9;
    #: fold 0.1: 1.85 / 4.56, 0.41 / 3.58 %, 8; hem -0.05: 1.84 / 4.56, 0.40 / 3.57 %, 8)
    opening_margins: tuple = (("hem", 0.0), ("fold", 0.15))
    affine_iterations: int = 10
    min_hole_length: float = 5.0  # cm: shorter scan boundary loops are ignored
    #: cm, per labelling round (body openings; all; all again): scan boundary
    #: farther than this from every opening is a hole
    label_distance: tuple = (3.0, 8.0, 3.0)
    min_opening_segments: int = 10  # fewer labelled scan segments: the opening is not seen
    #: sleeve bottom fold (袖下): the scan loses it (a hole along each sleeve's
    #: bottom), so no match holds it and the sleeves came out 1-4.5 % short
    #: along the bolt. Soft landmark rows (weight ``fold_weight``, 0: off) push
    #: each fold vertex (not on an opening) outward along the fold's direction
    #: (from the sleeve's mid-plane ``fold_inset`` cm up the bolt through the
    #: vertex) to the scan's extreme in that direction among the scan points
    #: within ``fold_reach`` cm, plus ``fold_round`` x half the sheets'
    #: distance at the inset (a fold of two sheets closes in a half circle),
    #: never inward; in the last ``fold_levels`` stiffness levels (needs uv).
    #: 11 shipped scans: 4.15 -> 3.79 mm mean, 10.07 -> 8.52 mm p95
    fold_weight: float = 10.0
    #: ... and the sleeve's sewn outer edge below the cuff (袖口下, fold kind
    #: 2), which the scan loses too: on tall_9AT its true points lie 19-35 mm
    #: from the scan, and the edge came out up to 1 cm in. Its two sheets meet
    #: at a seam, not round a fold: ``seam_round`` instead of ``fold_round``.
    #: 13 shipped scans, mean / p95 (tall_9AT's mean): without 2.22 / 5.19
    #: (3.08), with 2.22 / 5.18 (2.97); L_short_arm 2.42 -> 2.48, LL_15AR
    #: 2.56 -> 2.63, tall_slim 2.56 -> 2.52. With ``coverage`` 0.4: without
    #: 2.14 / 5.11 (3.07); seam_round 0: 2.15 / 5.10 (3.02), 0.5: 2.14 / 5.10
    #: (2.95), 1: 2.19 / 5.17 (2.82)
    sleeve_seam_fold: bool = True
    seam_round: float = 0.5
    fold_levels: int = 5
    fold_inset: float = 6.0
    fold_reach: float = 2.5
    fold_round: float = 1.0
    #: sleeve top fold (袖山): the two sheets meet at a sharp ridge, which the
    #: scanner's reconstruction rounds off, and the sleeve, a flat bag, slides
    #: freely up and down in its own plane: the sleeves sat 2-5 mm too close
    #: to the template's height (too high with long arms, too low with short
    #: ones). Soft landmark rows (weight ``ridge_weight``, 0: off) hold each
    #: top-fold vertex (not on an opening) at the scan's extreme along the
    #: fold's outward direction (from the midpoint of its two vertices
    #: ``ridge_inset`` cm down the bolt on each side) within ``fold_reach``,
    #: plus ``ridge_offset`` (the generator's surface lies 1.7-2.0 mm beyond
    #: the scan's ridge on the sleeves of base_9AR, M_long_arm and
    #: L_short_arm), in or out, in the fold levels.
    #: 13 shipped scans: 2.60 -> 2.44 mm mean, 5.99 -> 5.99 p95, M_long_arm
    #: 3.32 -> 2.74 (offset 0: 2.50 / 6.08; 0.3: 2.43 / 5.97; weight 30: 2.41 /
    #: 6.04). The soft rows do not take the top fold all the way: it came
    #: out 0.5-2.5 mm low on every one of the 13 scans made since the colours
    #: are the samples' (1.68 mm on average; 0.25: 1.24; 0.4: 0.1 mm high;
    #: 0.5: 1.0). Not kept, since the sleeves that sat high enough went too
    #: high: 13 scans, mean / p95, dimensions mean / max, scans over 1 % max:
    #: 0.2: 1.87 / 4.59 mm, 0.41 / 3.43 %, 7; 0.3: 1.84 / 4.55, 0.40 / 3.39 %,
    #: 6; 0.4: 1.84 / 4.53, 0.39 / 3.33 %, 5 (袖付 within 1 % on S_7AR and
    #: S_long_arm), but M_long_arm 2.46 -> 2.61 mm, its sleeves 2.3 -> 2.9 mm
    #: high; 0.5: 1.88 / 4.53, 0.40 / 3.30 %, 7
    ridge_weight: float = 10.0
    ridge_inset: float = 1.0
    ridge_offset: float = 0.2
    #: openings whose edges keep the template's length (shared out between the
    #: key rows, see ``key_rows``): the sizing gives every size the same 袖口
    #: and 身八つ口, and 振り changes only with 袖付 (kimono_tailoring.md), and a
    #: hemmed edge neither stretches nor gathers. Where the scan closes an opening's
    #: narrow end, the data pulled those edges in (身八つ口 -10 %, 袖口 -7 %
    #: short); with them held, over the 13 shipped scans: 3.52 -> 3.32 mm mean,
    #: 7.81 -> 7.32 p95, 身八つ口 -0.1 %, 袖口 -0.3 % (all seven openings held,
    #: hem, fold and neckline at their ASAP rest length: 3.32 / 7.34; weight
    #: 100 or 300 on all seven: 3.40 / 7.46, 3.35 / 7.36)
    hem_openings: tuple = ("cuff_L", "cuff_R", "underarm_L", "underarm_R")
    hem_weight: float = 1000.0
    #: the collar band's centre back (erihaba's edge set: the collar is a strip
    #: folded in half, 3 寸 wide in every size) keeps its length too, with the
    #: hemmed openings' weight (needs the centre back and the template's
    #: dimensions). Pulled at its top by the neckline and held nowhere along
    #: the smooth back, it stretched: 13 shipped scans, mean / p95, dimensions
    #: mean / max: 2.21 / 5.12 mm, 0.74 / 7.15 % -> 2.21 / 5.12 mm, 0.61 /
    #: 7.50 % (erihaba 5.7 -> 0.04 % on tall_9AT); the fit's leave-one-out
    #: error 4.01 / 8.82 mm either way, fresh bodies 2.39 / 6.21 -> 2.38 /
    #: 6.16. With every neckline vertex a landmark (``neck_back_reach`` 0)
    #: 2.20 / 5.05 mm, 1.13 / 17.0 % -> 2.20 / 5.04 mm, 0.67 / 7.98 %
    hold_collar_band: bool = True
    #: lines of the cloth held at the length the scan's sizing gives them
    #: (:data:`HELD_LINES`; needs the template's edge sets and dimensions, the
    #: scan's dimensions, and ``sized_stretch``), with the hemmed openings'
    #: weight, both sides of the garment. The scan's surface does not show
    #: them: the 衿肩あき corners lie on the neck opening's rounded scan edge
    #: (the back neckline came out 1.56 mm short to 2.99 mm long; on M_long_arm
    #: it dipped 9 mm at the centre back), the armhole seam and its top on the
    #: shoulder fold lie on a smooth surface (袖付 -1.40 to +1.89 %; 肩幅 up to
    #: +1.35 %, 袖幅 as much short: the seam slid along the sleeve). 13 shipped
    #: scans, mean / p95 mm, dimensions mean / max %, scans over 1 %, with the
    #: back of the neckline no landmark (``neck_back_reach`` 2.5): none held
    #: 1.87 / 4.59, 0.41 / 3.43, 7; 衿肩あき 1.90 / 4.65, 0.35 / 1.88, 6; with
    #: 袖付 1.87 / 4.56, 0.29 / 1.41, 2; with 肩幅 too 1.87 / 4.54, 0.27 / 1.04,
    #: 1 (short_wide's 袖幅); and the whole neckline as landmarks 1.82 / 4.38,
    #: 0.26 / 0.98, 0. The held dimensions measure the hold (0.57 % at most,
    #: the neckline's landmarks pulling against it); the 11 others 0.28 / 0.98 %
    #: (``benchmarks/correspond_report.py``). The whole neckline as landmarks
    #: without the hold pulled the corners in along the rounded edge: 1.85 /
    #: 4.50 mm, 0.56 / 5.93 %, 11 scans over 1 %
    held_dimensions: tuple = ("erikata_aki", "katahaba", "sodetsuke")
    #: cm: neckline vertices this close to the back of the neck loop (template
    #: z) are no landmarks. Where the collar stands close to the dress form's
    #: neck the scanner's surface runs on from the collar's edge to the neck
    #: and the colour cut falls off the edge (on base_9AR the scan's edge lies
    #: 2-12 mm from the true one at the back). 13 shipped scans, mean / p95,
    #: dimensions mean / max: 0 (all landmarks) 2.20 / 5.05 mm, 1.13 / 17.0 %
    #: (the collar band stretches to its edge while the back below stays
    #: low); 0.75: 2.21 / 5.12, 0.74 / 5.86 %; 1.5: 2.21 / 5.12, 0.74 / 7.15 %;
    #: 2.5: 2.21 / 5.13, 0.74 / 7.64 % (before the collar band was held). On
    #: the scans made while the neck stood through the back of the collar (see
    #: :mod:`kimono_pipeline.mannequin`):
    #: 3.32 -> 3.29 mm mean, 7.32 -> 7.24 p95, erihaba -9.1 -> +2.9 %. With
    #: ``widths``, 1.5 -> 2.5 (one more vertex each side of the back): 1.88 /
    #: 4.67 mm either way, dimensions 0.52 / 3.47 -> 0.50 / 3.62 % (肩幅 0.81
    #: -> 0.55 % mean, 裄 0.27 -> 0.15, 衿肩あき 1.08 -> 1.10). On the scans
    #: coloured from their range samples the back's scanned edge lies within
    #: 2.7 mm of the true one along the surface between the 衿肩あき corners
    #: (base_9AR, M_long_arm, tall_9AT, short_wide; 5.8 mm in at M_long_arm's
    #: centre back, a notch of one reconstruction cell; up to 5.3 mm at the
    #: rounded corners), and with the back
    #: neckline held (``held_dimensions``) its corners no longer slide in along
    #: the rounded edge: 2.5 -> 0 took the 13 scans from 1.87 / 4.54 mm, 0.27 /
    #: 1.04 % to 1.82 / 4.38 mm, 0.26 / 0.98 % (着丈 0.93 -> 0.69 % at most);
    #: without the hold 0 made 衿肩あき 5.9 % short
    neck_back_reach: float = 0.0
    #: centre back (着丈): the back is smooth and its neckline no landmark, so
    #: nothing on the surface says where along the back the cloth lies: above
    #: the ohashori fold the corresponded centre back came out 1.8-1.9 cm short
    #: on tall_9AT, tall_slim and M_long_arm, its top 1-1.5 cm low (measured
    #: while the dress form's neck hid the back of their collars, like the
    #: figures below; on the scans made since, all five levels: 2.21 -> 2.31
    #: mm mean, 5.12 -> 5.51 p95). With the scan's tailoring dimensions, soft
    #: landmark rows (weight ``centre_back_weight``, 0: off) hold the
    #: template's 着丈 line above the fold, below the collar band (the collar's
    #: edge is no landmark there),
    #: at the arc lengths that make the whole line 着丈 long
    #: (:meth:`Corresponder._centre_back_targets`; ``centre_back_hidden`` cm of
    #: the skirt's line lie under the fold), in the first ``centre_back_levels``
    #: stiffness levels: there the stiff ASAP term carries the back with the
    #: line; held in the soft levels too, the line moves alone and drags the back
    #: neckline (衿肩あき 10 % off on M_long_arm, 8.2 % now, 6.9 % without the
    #: term). 13 shipped scans: 2.44 -> 2.37 mm mean, 5.99 -> 5.61 p95, tall_9AT
    #: 3.44 -> 3.14 / 9.67 -> 7.24 (3 levels: 2.39 / 5.62; all five: 2.45 / 5.88;
    #: with rows on the collar band too, weight 20 or 3: 2.37 / 5.58, 2.40 / 5.79)
    centre_back_weight: float = 10.0
    centre_back_hidden: float = 2.5
    centre_back_levels: int = 2
    #: the line may grow or shrink by at most this fraction of 着丈 from where the
    #: affine start puts it: a scan filed under another body's measurements is
    #: not stretched to that body's 着丈 (petite_7AP's kimono filed as a 168 cm
    #: body's: 着丈 132.5 cm unclamped, 131.2 clamped, 130.1 without the term,
    #: 122.6 under its own body; the library's check rejects it on 裄)
    centre_back_reach: float = 0.03
    #: the pieces' stretch from the scan's tailoring dimensions (:data:`SIZED_STRETCH`)
    #: when :meth:`Corresponder.fit` is given them; False: measured on the fit
    sized_stretch: bool = True
    #: with the scan's dimensions, the rows of the upper body and the sleeves
    #: between their key rows (:func:`key_row_depths`) take the length the
    #: tailoring gives them (:meth:`Corresponder.key_row_stretch`), in the rest
    #: shape, along the hemmed openings and in the centre back's targets. A
    #: kimono for a body under 150 cm has a shorter 袖付 and 衽下がり but the
    #: same 身八つ口 and 袖口, so its rows are not the template's rows scaled: the
    #: sleeve's one row between the armhole's bottom and the cuff's is 1.6 x as
    #: long, and the 身八つ口's body side, held at the template's edge lengths,
    #: kept petite_7AP's body up to 9 mm low between the 身八つ口's bottom and
    #: the armhole. 13 shipped scans: 2.37 -> 2.28 mm mean, 5.61 -> 5.26 p95,
    #: petite_7AP 3.32 / 9.56 -> 2.21 / 5.03, the others within 0.04 mm (the
    #: upper body's rows alone: 2.34 / 5.45, petite_7AP 2.99 / 7.50; above the
    #: ohashori band only 3.00 / 7.56; its rest shape alone, without the
    #: 身八つ口's edges, 3.15 / 8.28; the centre back alone 3.31 / 9.17)
    key_rows: bool = True
    #: with the scan's dimensions, the body panels' stretch across the bolt
    #: comes face by face from the tailoring's widths
    #: (:meth:`Corresponder.width_stretch`) instead of one ratio per piece
    #: (肩幅 above the skirt, 前幅 + 後幅 in it): beside the centre back the
    #: 衿肩あき and the collar keep their width in every size, so the back's
    #: sides take all of its change. With the one ratio, M_long_arm's back
    #: neckline (衿肩あき, 8.71 cm in every size) came out 7.1 % long,
    #: tall_9AT's 5.6 %. 13 shipped scans, mean / p95, dimensions mean / max
    #: (``neck_back_reach`` 1.5): 2.00 / 5.07 mm, 0.62 / 7.12 % -> 1.94 /
    #: 4.66 mm, 0.56 / 3.71 % (the upper back alone), 1.92 / 4.67 mm, 0.54 /
    #: 3.47 % (and the fronts), 1.88 / 4.67 mm, 0.52 / 3.47 % (and the skirt).
    #: The true stretch of every face as the rest shape (an oracle) reaches
    #: 1.70 / 4.06 mm, 0.50 / 2.23 %: the rest of the error is the data's.
    #: Tried with it, not kept: the 着丈 line's edges held at its targets'
    #: lengths in every level: 1.92 / 4.61 mm, 0.50 / 3.77 % (着丈 0.05 %:
    #: the sizing's), but L_11AR's centre back 1.2 -> 2.1 mm off; no scan ->
    #: template pull on the faces of the back neckline: 1.89 / 4.69 mm, 0.52
    #: / 3.27 %; the collar's length sized (1) instead of measured: 衿肩あき
    #: 1.16 -> 1.62 % mean. Needs ``key_rows``; off with ``sized_stretch``
    widths: bool = True


# ----------------------------------------------------------------------------- loops


def boundary_loops(F: np.ndarray) -> list[np.ndarray]:
    """Ordered vertex indices of every boundary loop of ``F`` ((m, 3) int)."""
    import igl  # noqa: PLC0415

    return [np.asarray(L, dtype=np.int64) for L in igl.boundary_loop_all(np.asarray(F, dtype=np.int64))]


def loop_length(P: np.ndarray) -> float:
    """Length of the closed polyline ``P`` ((k, 3))."""
    return float(np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1).sum())


def template_openings(V: np.ndarray, F: np.ndarray, face_part: np.ndarray, part_names) -> dict:
    """Name the template's boundary loops by the parts they border.

    Returns ``{name: (k,) int}`` for the names of :data:`OPENINGS` plus
    ``skirt_top`` (hidden under the ohashori fold, so never a landmark).
    """
    names = list(part_names)
    vpart = [set() for _ in range(len(V))]
    for k in range(3):
        for v, p in zip(F[:, k], face_part, strict=True):
            vpart[v].add(names[p])
    comp = vertex_components(F, len(V))
    out = {}
    body = []
    for L in boundary_loops(F):
        parts = set().union(*(vpart[v] for v in L))
        side = "L" if V[L, 0].mean() > 0 else "R"
        if parts <= {f"sode_{side}"}:
            if loop_length(V[L]) > 10.0:  # the rounded corner leaves no real opening
                out[f"cuff_{side}"] = L
        elif f"sode_{side}" in parts:
            out[f"underarm_{side}"] = L
        elif "tomoeri" in parts:
            out["neck"] = L
        else:
            body.append(L)
    if "neck" not in out or len(body) != 3:
        raise CorrespondError("template: expected a neckline and three body loops (hem, fold, skirt top)")
    body.sort(key=lambda L: V[L, 1].mean())
    out["hem"] = body[0]
    neck_comp = comp[out["neck"][0]]
    upper = [L for L in body[1:] if comp[L[0]] == neck_comp]
    lower = [L for L in body[1:] if comp[L[0]] != neck_comp]
    if len(upper) != 1 or len(lower) != 1:
        raise CorrespondError("template: the fold edge must be on the upper body, the skirt top on the skirt")
    out["fold"], out["skirt_top"] = upper[0], lower[0]
    return out


def smooth_loop(P: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """Closed polyline ``P`` ((k, 3)) smoothed along its arc length (Gaussian,
    ``sigma`` cm): a scan's boundary zig-zags by a few mm where it was trimmed."""
    seg = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    total = seg.sum()
    d = np.abs(s[:, None] - s[None])
    d = np.minimum(d, total - d)
    W = np.exp(-0.5 * (d / sigma) ** 2) * seg[None]
    return (W @ P) / W.sum(axis=1, keepdims=True)


def loop_gaps(P: np.ndarray, *, window: float = 1.0, step: float = 0.1) -> np.ndarray:
    """Width of the opening at each vertex of the closed loop ``P`` ((k, 3)):
    the distance to the nearest point of the loop that runs the other way
    (tangents more than 120 deg apart), beyond ``window`` of arc length. On a
    slit it is the distance between its two edges; on a circle of radius r,
    sqrt(3) r.

    Returns
    -------
    (k,) float
    """
    Q = np.r_[P, P[:1]]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))]
    u = np.arange(0.0, s[-1], step)
    R = np.stack([np.interp(u, s, Q[:, a]) for a in range(3)], axis=1)

    def tangents(Y):
        t = np.roll(Y, -1, axis=0) - np.roll(Y, 1, axis=0)
        return t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)

    D = np.linalg.norm(P[:, None] - R[None], axis=2)
    arc = np.abs(s[:-1, None] - u[None])
    arc = np.minimum(arc, s[-1] - arc)
    D[(arc < window) | (tangents(P) @ tangents(R).T > -0.5)] = np.inf
    return D.min(axis=1)


def scan_boundary_segments(
    V: np.ndarray, F: np.ndarray, *, min_length: float, sigma: float, margin: float = 0.0, normals=None
):
    """Segments ``(a, b)`` ((s, 3) each) of the scan's boundary loops at least
    ``min_length`` long, each loop smoothed (:func:`smooth_loop`) and moved
    ``margin`` (cm) outward: across the loop, in the scan's tangent plane, away
    from the scanned surface. ``normals``: the scan's (k, 3) vertex normals, when
    the caller has them (:func:`vertex_normals` otherwise)."""
    A, B = [], []
    if margin:
        N = vertex_normals(V, F) if normals is None else normals
        face_of = np.zeros(len(V), dtype=np.int64)
        face_of[F.ravel()] = np.repeat(np.arange(len(F)), 3)  # one face at each vertex
        inward = V[F].mean(axis=1)[face_of] - V  # (n, 3): into the surface at a boundary vertex
    for L in boundary_loops(F):
        P = V[L]
        if loop_length(P) >= min_length:
            P = smooth_loop(P, sigma)
            if margin:
                out = np.cross(np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0), N[L])
                out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
                # the loop's direction fixes the side; the whole loop votes on it
                if np.einsum("ij,ij->", out, inward[L]) > 0:
                    out = -out
                P = P + margin * out
            A.append(P)
            B.append(np.roll(P, -1, axis=0))
    if not A:
        raise CorrespondError("the scan has no boundary: a kimono has open hem, cuffs and neckline")
    return np.concatenate(A), np.concatenate(B)


def label_segments(X, openings: dict, names, seg_a, seg_b, max_distance: float) -> np.ndarray:
    """Opening index (into ``names``) of every scan boundary segment: the
    opening whose template loop (at positions ``X``) is nearest, or -1 beyond
    ``max_distance``. One scan loop may so serve several openings (a hole
    that reached the fold edge) and an opening may be only partly seen."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    pts = np.concatenate([X[openings[n]] for n in names])
    lab = np.concatenate([np.full(len(openings[n]), i) for i, n in enumerate(names)])
    d, j = cKDTree(pts).query(0.5 * (seg_a + seg_b))
    out = lab[j]
    out[d > max_distance] = -1
    return out


def opening_segments(A0, B0, A1, B1, label, names, *, margin: float, margins=()) -> dict:
    """Each opening's scan boundary segments ``(a, b)`` ((s, 3) each), moved
    out by the opening's own margin (``margins``: (opening, cm) pairs or a
    mapping) or else by ``margin`` (cm).

    ``A0, B0``: the segments where the scan's boundary is, ``A1, B1``: the same
    moved 1 cm out (:func:`scan_boundary_segments`); ``label`` ((s,) int): the
    index in ``names`` of each segment's opening (others: none)."""
    own = dict(margins)
    out = {}
    for i, n in enumerate(names):
        on = np.asarray(label) == i
        m = own.get(n, margin)
        out[n] = (A0[on] + m * (A1[on] - A0[on]), B0[on] + m * (B1[on] - B0[on]))
    return out


def closest_on_segments(Q: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Closest point ((q, 3)) to each of ``Q`` on the segments ``A[i]``-``B[i]``."""
    e = B - A
    ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-12)
    w = np.clip(np.einsum("qkj,kj->qk", Q[:, None] - A[None], e) / ee, 0.0, 1.0)
    C = A[None] + w[..., None] * e[None]
    j = np.argmin(np.einsum("qkj,qkj->qk", Q[:, None] - C, Q[:, None] - C), axis=1)
    return C[np.arange(len(Q)), j]


# ----------------------------------------------------------------------------- fit


def _face_normals(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    return np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])


def _edge_slots(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3, d): edge vector of each face's slot k, from corner k+2 to corner k+1
    (the edge opposite corner k, as the cotangent weights are indexed)."""
    return np.stack([X[F[:, (k + 1) % 3]] - X[F[:, (k + 2) % 3]] for k in range(3)], 1)


def vertex_normals(X: np.ndarray, F: np.ndarray, VF=None) -> np.ndarray:
    """(n, 3) unit area-weighted vertex normals; ``VF`` is the (n, m) vertex-face
    incidence when it is precomputed."""
    if VF is None:
        m = len(F)
        VF = sp.csr_matrix((np.ones(3 * m), (F.T.ravel(), np.tile(np.arange(m), 3))), shape=(len(X), m))
    N = VF @ _face_normals(X, F)
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)


class Corresponder:
    """Precomputed template for :func:`correspond` (cot weights, incidence).

    Parameters
    ----------
    V : (n, 3) float
        Base template, cm.
    F : (m, 3) int
    face_part : (m,) int
    part_names : sequence of str
    uv : (m, 3, 2) float, optional
        The template's bolt UV (cm): the pieces' stretch groups and folds.
    settings : CorrespondSettings, optional
    template_dims : dict, optional
        The template's tailoring dimensions (cm).
    centre_back : (k, 2) int, optional
        The template's 着丈 edge set (``edges_kitake``): with the scan's
        dimensions, it holds the centre back's length.
    edge_sets : dict, optional
        The template's measurement edge sets, dimension -> (k, 2) int: with
        the scan's dimensions, they find the lines of
        :attr:`CorrespondSettings.held_dimensions`.
    """

    def __init__(
        self,
        V,
        F,
        face_part,
        part_names,
        uv=None,
        *,
        settings: CorrespondSettings | None = None,
        template_dims: dict | None = None,
        centre_back=None,
        edge_sets=None,
    ):
        from .arap import _cot_weights  # noqa: PLC0415

        self.V = np.asarray(V, float)
        self.F = np.asarray(F, np.int64)
        self.s = settings or CorrespondSettings()
        self.template_dims = template_dims
        self.edge_sets = dict(edge_sets or {})
        unknown = [k for k in self.s.held_dimensions if k not in HELD_LINES]
        if unknown:
            raise ValueError(f"held_dimensions: {unknown} (expected some of {sorted(HELD_LINES)})")
        self.openings = template_openings(self.V, self.F, face_part, part_names)
        n, F_ = len(self.V), self.F
        self.w = _cot_weights(self.V[F_])  # (m, 3): weight k is of the edge opposite corner k
        ei = np.concatenate([F_[:, (k + 1) % 3] for k in range(3)])
        ej = np.concatenate([F_[:, (k + 2) % 3] for k in range(3)])
        ew = self.w.T.ravel()
        self.L = sp.coo_matrix(
            (
                np.concatenate([ew, ew, -ew, -ew]),
                (
                    np.concatenate([ei, ej, ei, ej]),
                    np.concatenate([ei, ej, ej, ei]),
                ),
            ),
            shape=(n, n),
        ).tocsc()
        # signed edge-slot incidence: b = D @ (per-slot vectors)
        m = len(F_)
        rows = np.concatenate([ei, ej])
        cols = np.concatenate([np.arange(3 * m), np.arange(3 * m)])
        vals = np.concatenate([np.ones(3 * m), -np.ones(3 * m)])
        self.D = sp.csr_matrix((vals, (rows, cols)), shape=(n, 3 * m))
        # vertices on the openings used as landmarks
        self.on_opening = np.zeros(n, bool)
        for name in OPENINGS:
            if name in self.openings:
                self.on_opening[self.openings[name]] = True
        self._init_stretch_groups(uv, face_part, part_names)
        hemmed = self.on_opening[F_].any(axis=1)
        self.scale_lo = np.where(hemmed, self.s.opening_scale_range[0], self.s.scale_range[0])
        self.scale_hi = np.where(hemmed, self.s.opening_scale_range[1], self.s.scale_range[1])
        self._init_sleeve_fold(uv, face_part, part_names)
        self._init_centre_back(centre_back)
        self._init_hems(face_part, part_names)
        # vertex <- face incidence for area-weighted vertex normals
        self.VF = sp.csr_matrix((np.ones(3 * m), (F_.T.ravel(), np.tile(np.arange(m), 3))), shape=(n, m))

    def _init_stretch_groups(self, uv, face_part, part_names) -> None:
        """Cloth parts of another size are the same rectangles, longer or wider:
        one stretch along the bolt's width (u) and one along its length (v) per
        part and component (skirt, upper body), the body's parts split at the
        ohashori band's top, describe a size change."""
        self.uv = None
        if uv is None:
            return
        F = self.F
        self.uv = np.asarray(uv, float)
        self.duv = _edge_slots(self.uv.reshape(-1, 2), np.arange(3 * len(F)).reshape(-1, 3))
        self.duv_inv = np.linalg.inv(self.duv[:, 1:].transpose(0, 2, 1))  # (m, 2, 2)
        self.J0 = self._jacobian(self.V)  # (m, 3, 2): template UV -> 3D
        self.J0n = np.linalg.norm(self.J0, axis=1)  # (m, 2)
        vcomp = vertex_components(F, len(self.V))
        comp = vcomp[F[:, 0]]
        key = np.asarray(face_part) * (comp.max() + 1) + comp
        # the ohashori's outer layer changes its height between sizes far more
        # than the bodice above it: faces below ohashori_band_top form groups of
        # their own. Not in the sleeves: the scan loses their bottom, and a lower
        # sleeve with a stretch of its own followed the fit there (whole
        # sleeves, 13 shipped scans: 3.85 -> 3.65 mm mean, 8.53 -> 8.18 p95)
        sleeves = [i for i, n in enumerate(part_names) if str(n).startswith("sode")]
        sleeve = np.isin(np.asarray(face_part), sleeves)
        band = (self.V[F].mean(axis=1)[:, 1] < self.s.ohashori_band_top) & ~sleeve
        _, first, self.group = np.unique(key * 2 + band, return_index=True, return_inverse=True)
        self.group = self.group.ravel()
        names = [str(n) for n in part_names]
        skirt = comp == vcomp[self.openings["hem"][0]]
        #: "part", "part/skirt" (the hem's component) or "part/band" (the ohashori band)
        self.group_name = [
            names[face_part[f]] + ("/skirt" if skirt[f] else "/band" if band[f] else "") for f in first
        ]
        self.area = 0.5 * np.linalg.norm(_face_normals(self.V, F), axis=1)
        self.group_area = np.bincount(self.group, self.area)
        self._init_key_rows(face_part, names)

    def _init_key_rows(self, face_part, part_names) -> None:
        """Depth below the fold (cm along the bolt) and piece family (index
        into :data:`~kimono_pipeline.rows.KEY_ROW_PIECES`, -1: none) of the
        faces (``row_depth``, ``row_family``, (m,)) and vertices
        (``vertex_depth``, ``vertex_family``, (n,)) of the upper body and the
        sleeves (:func:`~kimono_pipeline.rows.template_rows`)."""
        self.row_depth = np.full(len(self.F), np.nan)
        self.vertex_depth = np.full(len(self.V), np.nan)
        self.row_family = np.full(len(self.F), -1)
        self.vertex_family = np.full(len(self.V), -1)
        if self.template_dims is None:
            return
        skirt = np.char.endswith(np.asarray(self.group_name)[self.group], "/skirt")
        r = template_rows(self.F, self.uv, face_part, part_names, self.template_dims, skirt)
        self.row_depth, self.row_family = r["face_depth"], r["face_family"]
        self.vertex_depth, self.vertex_family = r["vertex_depth"], r["vertex_family"]
        self.key_depth = r["key_depth"]
        # the body panels' faces behind: of each piece's two halves along the
        # bolt, either side of its fold (the middle of its rectangle in the
        # template's cutting layout), the one with the lower mean z (the
        # template faces +z); the upper faces' distance across the bolt from
        # the centre back seam, the piece's lowest u (the same straight edge is
        # the okumi seam in front); the skirt faces' height above the hem
        # along the bolt (a hem at each end of the rectangle)
        self.upper_back = np.zeros(len(self.F), bool)
        self.skirt_back = np.zeros(len(self.F), bool)
        self.cloth_u = np.full(len(self.F), np.nan)
        self.skirt_height = np.full(len(self.F), np.nan)
        upper = self.row_family == list(KEY_ROW_PIECES).index("migoro")
        rects = cutting_layout(self.template_dims).rects
        zc = self.V[self.F].mean(axis=1)[:, 2]
        v = self.uv[:, :, 1].mean(axis=1)
        names = [str(n) for n in part_names]
        for p in (names.index(n) for n in KEY_ROW_PIECES["migoro"] if n in names):
            piece = np.asarray(face_part) == p
            r_p = rects[names[p]]
            lo, hi = v - r_p.v0, r_p.v0 + r_p.length - v  # along the bolt from either end
            halves = [piece & (lo < hi), piece & (lo > hi)]
            back = min(halves, key=lambda h: zc[h].mean() if h.any() else np.inf)
            self.upper_back |= back & upper
            self.skirt_back |= back & skirt
            m = piece & upper
            u = self.uv[m, :, 0]
            self.cloth_u[m] = u.mean(axis=1) - u.min()
            m = piece & skirt
            self.skirt_height[m] = np.minimum(lo, hi)[m]

    def _init_hems(self, face_part, part_names) -> None:
        """The edges along :attr:`CorrespondSettings.hem_openings`, the collar
        band's centre back (:attr:`CorrespondSettings.hold_collar_band`) and
        the seams of :attr:`CorrespondSettings.held_dimensions`: ``Dh`` ((n, k)
        signed incidence), ``Lh = Dh Dh^T``, ``hem_len`` ((k,) template
        lengths, cm) and ``hem_held`` ((k,) the held dimension's name, or "")."""
        loops = [self.openings[n] for n in self.s.hem_openings if n in self.openings]
        i = np.concatenate(loops) if loops else np.zeros(0, np.int64)
        j = np.concatenate([np.roll(L, -1) for L in loops]) if loops else i
        if self.s.hold_collar_band and len(self.cb_upper) > 1 and "erihaba" in (self.template_dims or {}):
            top = self.cb_upper[self.cb_band]
            i, j = np.r_[i, top[:-1]], np.r_[j, top[1:]]
        held = [""] * len(i)
        for name in self.s.held_dimensions if self.s.sized_stretch else ():
            ij = self._held_edges(name, face_part, part_names)
            if ij is not None:
                i, j = np.r_[i, ij[:, 0]], np.r_[j, ij[:, 1]]
                held += [name] * len(ij)
        k, n = len(i), len(self.V)
        cols = np.r_[np.arange(k), np.arange(k)]
        self.Dh = sp.csr_matrix((np.r_[np.ones(k), -np.ones(k)], (np.r_[i, j], cols)), shape=(n, k))
        self.Lh = (self.Dh @ self.Dh.T).tocsc()
        self.hem_ij = (i, j)
        self.hem_len = np.linalg.norm(self.V[i] - self.V[j], axis=1)
        self.hem_held = np.array(held, dtype=object)

    def held_factor(self, dims: dict | None) -> np.ndarray:
        """(k,) float: the factor on each held edge's template length
        (``hem_held``) that gives its line the length of ``dims`` (cm,
        :data:`HELD_LINES`); 1 elsewhere and without dimensions."""
        out = np.ones(len(self.hem_len))
        td = self.template_dims or {}
        for name in np.unique(self.hem_held[self.hem_held != ""]):
            length = HELD_LINES[name][0]
            try:
                out[self.hem_held == name] = length(dims) / length(td)
            except (KeyError, TypeError):  # no dimensions: the template's length
                pass
        return out

    def _held_edges(self, name, face_part, part_names) -> np.ndarray | None:
        """(k, 2) int: the template edges whose length dimension ``name``
        gives (:data:`HELD_LINES`), on both sides of the garment, or None where
        the template lacks what finds them.

        ``sodetsuke``: the armhole seams, the edges a sleeve's faces share with
        the body's (twice 袖付 each, down the front and the back). The others:
        the template's edge set of the dimension, less those of the dimensions
        it is measured on from, and their mirror images in the centre plane."""
        if name == "sodetsuke":
            names = [str(p) for p in part_names]
            fp = np.asarray(face_part)
            sleeve = np.isin(fp, [k for k, p in enumerate(names) if p.startswith("sode")])
            body = np.isin(fp, [k for k, p in enumerate(names) if p.startswith("migoro")])
            if not sleeve.any() or not body.any():
                return None
            n = len(self.V)
            E = np.sort(np.concatenate([self.F[:, [0, 1]], self.F[:, [1, 2]], self.F[:, [2, 0]]]), axis=1)
            key = E[:, 0] * n + E[:, 1]
            shared = np.intersect1d(key[np.tile(sleeve, 3)], key[np.tile(body, 3)])
            return np.c_[shared // n, shared % n]
        _, less = HELD_LINES[name]
        if any(k not in self.edge_sets for k in (name, *less)):
            return None
        E = np.sort(np.asarray(self.edge_sets[name], np.int64), axis=1)
        for k in less:
            E = E[~(E[:, None, :] == np.sort(self.edge_sets[k], axis=1)[None]).all(axis=2).any(axis=1)]
        from scipy.spatial import cKDTree  # noqa: PLC0415

        d, mirror = cKDTree(self.V).query(self.V[E] * [-1.0, 1.0, 1.0])
        E = np.r_[E, mirror[(d < 1e-4).all(axis=1)]]
        return np.unique(np.sort(E, axis=1), axis=0)

    def _hem_rhs(self, X: np.ndarray, length: np.ndarray) -> np.ndarray:
        """Right-hand side of the hem rows: each edge at ``length`` ((k,) cm),
        in its current direction."""
        d = X[self.hem_ij[0]] - X[self.hem_ij[1]]
        d *= (length / np.maximum(np.linalg.norm(d, axis=1), 1e-12))[:, None]
        return self.Dh @ d

    def _init_sleeve_fold(self, uv, face_part, part_names) -> None:
        """The sleeve's folds: a sleeve piece runs along the bolt from the
        bottom fold over the top fold and back down, so its two bolt ends (min
        and max v) meet on the same vertices, and the top fold is the middle of
        its bolt length. ``fold_idx`` are those vertices (not on an opening),
        ``fold_kind`` 0 for the bottom, 1 for the top, 2 for the sewn edge
        below the cuff (the piece's cuff-side column, with
        :attr:`CorrespondSettings.sleeve_seam_fold`); ``fold_in`` (k, 2) the
        vertices ``fold_inset`` (bottom) or ``ridge_inset`` (top) cm along the
        bolt from each, front and back (same u), or ``fold_inset`` cm across it
        on the front and the back sheet (the sewn edge), whose midpoint lies
        inside the sleeve."""
        self.fold_idx = np.zeros(0, np.int64)
        self.fold_in = np.zeros((0, 2), np.int64)
        self.fold_kind = np.zeros(0, np.int64)
        if uv is None:
            return
        from scipy.spatial import cKDTree  # noqa: PLC0415

        names = list(part_names)
        idx, inn, kind = [], [], []
        for p, name in enumerate(names):
            if not name.startswith("sode_"):
                continue
            fm = np.asarray(face_part) == p
            vv = self.F[fm].ravel()
            U = np.asarray(uv, float)[fm].reshape(-1, 2)
            lo, hi = U[:, 1].min(), U[:, 1].max()
            tol = 1e-6 * max(hi - lo, 1.0)
            both = np.intersect1d(vv[U[:, 1] <= lo + tol], vv[U[:, 1] >= hi - tol])
            both = both[~self.on_opening[both]]
            if not len(both):
                continue
            tree = cKDTree(U)
            u_of = {v: U[vv == v][0, 0] for v in both}
            for v in both:
                _, a = tree.query([u_of[v], lo + self.s.fold_inset])
                _, b = tree.query([u_of[v], hi - self.s.fold_inset])
                idx.append(v)
                inn.append((vv[a], vv[b]))
                kind.append(0)
            mid = 0.5 * (lo + hi)
            if self.s.sleeve_seam_fold:
                # the cuff-side column below the cuff (袖口下), front sheet's
                # bolt position: its two sheets meet there as at the bottom fold
                umax = U[:, 0].max()
                edge = np.unique(vv[(U[:, 0] >= umax - tol) & (U[:, 1] < mid - tol)])
                edge = edge[~self.on_opening[edge] & ~np.isin(edge, both)]
                for v in edge:
                    vf = U[(vv == v) & (U[:, 1] < mid), 1][0]
                    _, a = tree.query([umax - self.s.fold_inset, vf])
                    _, b = tree.query([umax - self.s.fold_inset, lo + hi - vf])
                    idx.append(v)
                    inn.append((vv[a], vv[b]))
                    kind.append(2)
            # the top fold (袖山) runs along the middle of the piece's bolt length
            top = np.unique(vv[np.abs(U[:, 1] - mid) <= tol])
            for v in top[~self.on_opening[top]]:
                u = U[vv == v][0, 0]
                _, a = tree.query([u, mid - self.s.ridge_inset])
                _, b = tree.query([u, mid + self.s.ridge_inset])
                idx.append(v)
                inn.append((vv[a], vv[b]))
                kind.append(1)
        if idx:
            self.fold_idx = np.asarray(idx, np.int64)
            self.fold_in = np.asarray(inn, np.int64)
            self.fold_kind = np.asarray(kind, np.int64)

    def _init_centre_back(self, edges) -> None:
        """The 着丈 line ``edges`` ((k, 2) int, two chains: the skirt's and the
        upper body's): ``cb_upper`` the upper chain's vertices from the fold
        up, ``cb_lower`` the skirt's from the hem up (empty without edges),
        ``cb_band`` which of ``cb_upper`` lie in the collar band (erihaba / 2
        from the top)."""
        self.cb_upper = self.cb_lower = np.zeros(0, np.int64)
        self.cb_band = np.zeros(0, bool)
        if edges is None or not len(edges):
            return
        chains = _chains(np.asarray(edges, np.int64))
        if len(chains) != 2:
            raise CorrespondError(f"centre_back: expected the 着丈 line in two chains, got {len(chains)}")
        chains = [c if self.V[c[0], 1] < self.V[c[-1], 1] else c[::-1] for c in chains]
        lower, upper = sorted(chains, key=lambda c: self.V[c, 1].max())
        self.cb_lower, self.cb_upper = lower, upper
        seg = np.linalg.norm(np.diff(self.V[upper], axis=0), axis=1)
        self.cb_from_top = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
        self.cb_band = self.cb_from_top < 0.5 * (self.template_dims or {}).get("erihaba", 0.0) + 1e-6
        # the skirt's top, under the fold: no scan point sees it
        hidden = self.V[lower, 1] > self.V[upper[0], 1] - self.s.centre_back_hidden
        self.cb_seen = int(np.argmax(hidden)) - 1 if hidden.any() else len(lower) - 1
        self.cb_tail = float(np.linalg.norm(np.diff(self.V[lower[self.cb_seen :]], axis=0), axis=1).sum())

    def _centre_back_targets(self, X: np.ndarray, dims: dict, scene, start: float) -> np.ndarray:
        """Where the upper centre-back vertices go (the 着丈 line above the fold).

        The whole line, hem to collar, is 着丈 long. Its skirt part is measured
        on the fit (the hem and the fold are landmarks), except the last
        ``centre_back_hidden`` cm under the fold, which keeps the template's
        length sized by 着丈. Of the rest, the part from the 身八つ口's bottom
        level to the collar (袖付 + 身八つ口 - 繰越 long) is sized by those
        dimensions, between the key rows (:attr:`CorrespondSettings.key_rows`),
        and the part below it takes the remainder. Each vertex keeps
        its template arc length within its part; the targets are put on the
        current line (continued along its top tangent where it must grow),
        then onto the scan. The upper chain's length stays within
        ``centre_back_reach`` x 着丈 of ``start`` (cm).
        """
        import open3d as o3d  # noqa: PLC0415

        td = self.template_dims
        ratio = dims["kitake"] / td["kitake"]
        lower = np.linalg.norm(np.diff(X[self.cb_lower[: self.cb_seen + 1]], axis=0), axis=1).sum()
        lower += self.cb_tail * ratio
        reach = self.s.centre_back_reach * dims["kitake"]
        total = np.clip(dims["kitake"] - lower, start - reach, start + reach)  # the upper chain's length
        top = dims["sodetsuke"] + dims["miyatsuguchi"] - dims["kurikoshi"]
        top_t = td["sodetsuke"] + td["miyatsuguchi"] - td["kurikoshi"]
        a = self.cb_from_top  # template arc length from the collar down, (k,)
        a_t = self.cb_from_top[0]
        far = (a_t - top_t) if a_t > top_t else 1.0
        knots = self._key_row_knots(dims)
        if knots is None:
            sized = a * top / top_t
        else:  # depth below the shoulder fold, template -> scan, less the 繰越
            sized = np.interp(td["kurikoshi"] + a, *knots[0]) - dims["kurikoshi"]
        want_from_top = np.where(a <= top_t, sized, top + (a - top_t) * (total - top) / far)
        want = total - want_from_top
        P = X[self.cb_upper]
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        Q = np.stack([np.interp(want, s, P[:, k]) for k in range(3)], 1)
        beyond = want > s[-1]
        if beyond.any():
            tangent = (P[-1] - P[-2]) / seg[-1]
            Q[beyond] = P[-1] + (want[beyond] - s[-1])[:, None] * tangent
        ans = scene.compute_closest_points(o3d.core.Tensor(Q.astype(np.float32)))
        return ans["points"].numpy().astype(float)

    def _fold_targets(self, X: np.ndarray, tree, P_scan: np.ndarray, reach: float) -> np.ndarray:
        """Where each fold vertex should go. The scanner leaves the fold itself
        out (the sleeve's bottom is a hole in the scan), but the fold lies at
        least as far out as every scan point of the sleeve: each vertex is
        moved along the fold's outward direction (from the midpoint of its two
        inset vertices, inside the sleeve, through the vertex) to the scan's
        extreme in that direction among the scan points within ``reach`` cm,
        or stays where it is when it is already beyond it. The top fold is
        scanned, but rounded off: its vertices go to the scan's extreme plus
        ``ridge_offset``, in or out."""
        M = 0.5 * (X[self.fold_in[:, 0]] + X[self.fold_in[:, 1]])
        P = X[self.fold_idx]
        d = P - M
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
        # the scan loses the fold where its two sheets, ``sep`` apart up the
        # bolt, round off: ``fold_round`` * sep / 2 beyond the scan's extreme
        sep = np.linalg.norm(X[self.fold_in[:, 0]] - X[self.fold_in[:, 1]], axis=1)
        ext = np.zeros(len(P))
        for i, nb in enumerate(tree.query_ball_point(P, reach)):
            if nb:
                far = float(((P_scan[nb] - P[i]) @ d[i]).max())
                if self.fold_kind[i] == 1:  # the scanned top fold: the scan's ridge, ridge_offset short
                    ext[i] = far + self.s.ridge_offset
                else:
                    rnd = self.s.fold_round if self.fold_kind[i] == 0 else self.s.seam_round
                    ext[i] = max(0.0, far + 0.5 * rnd * sep[i])
        return P + ext[:, None] * d

    def _jacobian(self, X: np.ndarray) -> np.ndarray:
        return _edge_slots(X, self.F)[:, 1:].transpose(0, 2, 1) @ self.duv_inv  # (m, 3, 2)

    def stretch_of_dims(self, dims: dict | None) -> np.ndarray:
        """(g, 2) float: the u and v stretch of each stretch group that the
        scan's tailoring dimensions ``dims`` (cm) give (:data:`SIZED_STRETCH`),
        NaN where they give none (or no ``dims``, template dimensions or UV)."""
        out = np.full((len(self.group_area) if self.uv is not None else 0, 2), np.nan)
        if dims is None or self.uv is None or self.template_dims is None:
            return out
        for prefix, comp, across, along in SIZED_STRETCH:
            for keys in (across, along):
                missing = [k for k in keys if k not in dims or k not in self.template_dims]
                if missing:
                    raise CorrespondError(f"dims: no {missing[0]!r} (cm) for the {prefix} pieces' stretch")
            r = [
                sum(dims[k] for k in ks) / sum(self.template_dims[k] for k in ks) if ks else np.nan
                for ks in (across, along)
            ]
            for g, name in enumerate(self.group_name):
                if name.startswith(prefix) and (comp is None or name.partition("/")[2] == comp):
                    out[g] = r
        return out

    def _key_row_knots(self, dims: dict | None):
        """Per piece family of :data:`KEY_ROW_PIECES`, (template, scan)
        depths (cm, increasing) of the fold and the key rows
        (:func:`key_row_depths`); None when they are not used: no ``dims``, no
        template dimensions or UV, :attr:`CorrespondSettings.key_rows` off, or
        rows of ``dims`` not in the template's order."""
        if dims is None or self.uv is None or self.template_dims is None or not self.s.key_rows:
            return None
        return key_row_knots(self.key_depth, key_row_depths(dims))

    def key_row_stretch(self, dims: dict | None) -> tuple[np.ndarray, np.ndarray]:
        """The stretch along the bolt that the key rows of ``dims`` (cm,
        :func:`key_row_depths`) give the upper body and the sleeves: each row
        interval between two key rows takes the length the tailoring gives it,
        the rows inside it share it evenly.

        Returns
        -------
        faces : (m,) float
            Factor on each face's stretch along the bolt, 1 off those pieces,
            below the lowest key row and without ``dims``; normalised to an
            area-weighted mean of 1 over each stretch group, whose own stretch
            stays as it was (measured on the fit, or sized).
        hems : (k,) float
            Factor on each hem edge's length (:meth:`_init_hems`): the
            身八つ口's body side and the sleeve's openings share their lengths
            out so too.
        """
        faces = np.ones(len(self.F))
        hems = np.ones(len(self.hem_len))
        knots = self._key_row_knots(dims)
        if knots is None:
            return faces, hems

        def at(depth, family):
            out = np.ones(len(depth))
            for fam, (t, b) in enumerate(knots):
                slope = np.diff(b) / np.diff(t)
                j = np.clip(np.searchsorted(t, depth, side="right") - 1, 0, len(slope) - 1)
                ok = (family == fam) & np.isfinite(depth) & (depth < t[-1])
                out[ok] = slope[j[ok]]
            return out

        faces = at(self.row_depth, self.row_family)
        ng = len(self.group_area)
        faces /= (np.bincount(self.group, self.area * faces, ng) / self.group_area)[self.group]
        i, j = self.hem_ij
        fi, fj = self.vertex_family[i], self.vertex_family[j]
        # an edge off the armhole seam is its own piece's (the seam is the sleeve's)
        fam = np.where((fi >= 0) & (fj >= 0), np.minimum(fi, fj), -1)
        hems = at(0.5 * (self.vertex_depth[i] + self.vertex_depth[j]), fam)
        return faces, hems

    def width_stretch(self, dims: dict | None) -> np.ndarray:
        """The stretch across the bolt that the tailoring's widths give the body
        panels' faces, face by face.

        A body panel is a strip of the bolt's width; the seams decide how much
        of it shows. On the back, the centre ``衿肩あき + 衿幅 / 2`` beside the
        centre back seam (the back neckline and the collar on it) is the same
        in every size, and the rest of the half back, out to the side seam,
        takes the back's width: 後幅 from the hem up to the 身八つ口's bottom,
        then a straight line to 肩幅 at the shoulder fold. In front, the panel
        runs from 前幅 at the hem row to 抱幅 at the 身八つ口's bottom, and
        from there to the fold, where it is the back's cloth folded over, to
        the back's side stretch. Each face is stretched by the scan's width at
        its depth (the template's depth through the key rows' map) over the
        template's; the true stretch of the 13 shipped scans' faces follows it
        (M_long_arm: 0.98-1.02 beside the centre back, 1.15-1.16 at its sides
        and 1.15-1.16 in front at the fold, where this gives 1.00 and 1.151).
        Below the ohashori fold, the skirt's back is 後幅 wide, its front 前幅
        at the hem, widening along the same side seam (the true stretch of the
        skirt's faces within median 1e-5, p95 0.002 of this on every scan; of
        one ratio of their sums, median 0.0017-0.0066).

        Returns
        -------
        (m,) float
            The u stretch, NaN off those faces, or everywhere without ``dims``,
            template dimensions, UV or key rows, or with
            :attr:`CorrespondSettings.widths` off.
        """
        out = np.full(len(self.F), np.nan)
        knots = self._key_row_knots(dims)
        if knots is None or not self.s.widths:
            return out
        need = ("katahaba", "dakihaba", "maehaba", "ushirohaba", "erikata_aki", "erihaba", "kitake")
        for k in need:
            if k not in dims or k not in self.template_dims:
                raise CorrespondError(f"dims: no {k!r} (cm) for the body panels' widths")
        td = self.template_dims

        def middle(d):  # beside the centre back: the neckline and the collar
            return d["erikata_aki"] + 0.5 * d["erihaba"]

        def sb(d):  # the 身八つ口's bottom, below the fold
            return d["sodetsuke"] + d["miyatsuguchi"]

        def back_side(d, depth):
            w = d["katahaba"] + (d["ushirohaba"] - d["katahaba"]) * np.clip(depth / sb(d), 0.0, 1.0)
            return w - middle(d)

        def front_low(d, height):  # below the 身八つ口: a straight side seam, 前幅 -> 抱幅
            top = d["kitake"] + d["kurikoshi"] - sb(d)  # the 身八つ口's bottom above the hem row
            return d["maehaba"] + (d["dakihaba"] - d["maehaba"]) * height / top

        def fold(d):  # the shoulder fold above the hem row
            return d["kitake"] + d["kurikoshi"]

        f = np.flatnonzero(np.isfinite(self.row_depth) & ~np.isnan(self.cloth_u))
        dt = self.row_depth[f]
        t, b = knots[list(KEY_ROW_PIECES).index("migoro")]
        ds = np.where(dt <= t[-1], np.interp(dt, t, b), dt - t[-1] + b[-1])  # below the key rows: as deep
        back = self.upper_back[f]
        side = back_side(dims, ds) / back_side(td, dt)
        inner = back & (self.cloth_u[f] < middle(td))
        at_fold = back_side(dims, 0.0) / back_side(td, 0.0)
        up = at_fold + (dims["dakihaba"] / td["dakihaba"] - at_fold) * np.clip(dt / sb(td), 0.0, 1.0)
        low = front_low(dims, fold(dims) - ds) / front_low(td, fold(td) - dt)
        front = np.where(dt <= sb(td), up, low)
        out[f] = np.where(inner, middle(dims) / middle(td), np.where(back, side, front))
        f = np.flatnonzero(np.isfinite(self.skirt_height))
        h = self.skirt_height[f]
        front = front_low(dims, h) / front_low(td, h)
        out[f] = np.where(self.skirt_back[f], dims["ushirohaba"] / td["ushirohaba"], front)
        return out

    def _part_rest(
        self,
        X: np.ndarray,
        sized: np.ndarray | None = None,
        rows: np.ndarray | None = None,
        across: np.ndarray | None = None,
    ):
        """ASAP rest shape: the template with each stretch group's u and v
        stretch measured on ``X`` (area-weighted mean over the group, clamped),
        or ``sized`` ((g, 2), :meth:`stretch_of_dims`) where that is not NaN;
        the stretch along the bolt times ``rows`` ((m,), :meth:`key_row_stretch`),
        across it ``across`` ((m,), :meth:`width_stretch`) where that is
        not NaN.

        A stretch linear in the bolt position measured worse (4.35 against
        4.15 mm on the 11 shipped scans): it follows the fit's own errors.
        """
        r = np.linalg.norm(self._jacobian(X), axis=1) / self.J0n  # (m, 2)
        ng = len(self.group_area)
        ab = np.stack([np.bincount(self.group, self.area * r[:, i], ng) for i in range(2)], 1)
        ab = np.clip(ab / self.group_area[:, None], *self.s.part_stretch_range)
        if sized is not None:
            ab = np.where(np.isnan(sized), ab, sized)
        ab = ab[self.group]
        if rows is not None:
            ab = ab * np.stack([np.ones(len(rows)), rows], 1)
        if across is not None:
            ab[:, 0] = np.where(np.isnan(across), ab[:, 0], across)
        dp = np.einsum("mij,mkj->mki", self.J0, self.duv * ab[:, None, :])
        return dp, np.einsum("mk,mki,mki->m", self.w, dp, dp)

    def _rest(self, X: np.ndarray):
        """Rest shape of the ASAP term: edge vectors (m, 3 slots, 3) and their weighted norm."""
        dp = _edge_slots(X, self.F)
        return dp, np.einsum("mk,mki,mki->m", self.w, dp, dp)

    def vertex_normals(self, X: np.ndarray) -> np.ndarray:
        return vertex_normals(X, self.F, self.VF)

    def _solve_blocks(self, ws, StWS, A, rhs, X0, lu):
        """Solve (ws L + blockdiag(A) + StWS) X = rhs (per-vertex 3x3 blocks ``A``)
        by conjugate gradients, preconditioned by the level's factorised
        isotropic matrix ``lu``."""
        from scipy.sparse.linalg import LinearOperator, cg  # noqa: PLC0415

        n = len(X0)
        K = (ws * self.L + StWS).tocsr()

        def matvec(x):
            Y = x.reshape(n, 3)
            return (K @ Y + np.einsum("ijk,ik->ij", A, Y)).ravel()

        def precond(x):
            return lu.solve(x.reshape(n, 3)).ravel()

        op = LinearOperator((3 * n, 3 * n), matvec=matvec, dtype=float)
        pre = LinearOperator((3 * n, 3 * n), matvec=precond, dtype=float)
        x, _ = cg(op, rhs.ravel(), x0=X0.ravel(), rtol=self.s.cg_rtol, maxiter=self.s.cg_maxiter, M=pre)
        return x.reshape(n, 3)

    def _coverage_pull(self, X, P, N, reject, step=1):
        """Scan -> template matches: each scan point pulls the template at its
        closest point (split over the face's vertices by barycentric weight).
        This is what moves a template edge out to where the scan continues
        (a sleeve's bottom fold, whose normal no scan point beside it shares).

        Returns the mean pull per vertex ((n, 3)) and its confidence in [0, 1].
        """
        import open3d as o3d  # noqa: PLC0415

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(X.astype(np.float32)), o3d.core.Tensor(self.F.astype(np.uint32)))
        ans = scene.compute_closest_points(o3d.core.Tensor(P.astype(np.float32)))
        C = ans["points"].numpy().astype(float)
        f = ans["primitive_ids"].numpy().astype(np.int64)
        uv = ans["primitive_uvs"].numpy().astype(float)
        Nf = np.nan_to_num(ans["primitive_normals"].numpy().astype(float))
        d = P - C
        ok = (np.linalg.norm(d, axis=1) <= reject) & (np.einsum("ij,ij->i", N, Nf) > self.s.normal_dot)
        bary = np.c_[1.0 - uv.sum(1), uv]  # open3d: uv are the weights of corners 1 and 2
        n = len(X)
        w = np.zeros(n)
        acc = np.zeros((n, 3))
        for k in range(3):
            vk = self.F[f[ok], k]
            bk = bary[ok, k]
            w += np.bincount(vk, bk, n)
            for a in range(3):
                acc[:, a] += np.bincount(vk, bk * d[ok, a], n)
        rev = acc / np.maximum(w, 1e-12)[:, None]
        return rev, np.minimum(w * step / self.s.coverage_points, 1.0)

    def _asap_rhs(self, X: np.ndarray, dp: np.ndarray, dp2: np.ndarray) -> np.ndarray:
        dx = _edge_slots(X, self.F)
        S = np.einsum("mk,mki,mkj->mij", self.w, dx, dp)
        # a triangle's covariance has rank 2: the normals fix the third axis
        # (and make the polar iteration applicable)
        nx = np.cross(dx[:, 0], dx[:, 1])
        nr = np.cross(dp[:, 0], dp[:, 1])
        nx /= np.maximum(np.linalg.norm(nx, axis=1, keepdims=True), 1e-12)
        nr /= np.maximum(np.linalg.norm(nr, axis=1, keepdims=True), 1e-12)
        size = np.sqrt(np.einsum("mij,mij->m", S, S) / 2.0)
        S = S + size[:, None, None] * np.einsum("mi,mj->mij", nx, nr)
        R = _rotations(S)
        Rdp = np.einsum("mij,mkj->mki", R, dp)
        scale = np.clip(np.einsum("mk,mki,mki->m", self.w, dx, Rdp) / dp2, self.scale_lo, self.scale_hi)
        e = (self.w * scale[:, None])[..., None] * Rdp  # (m, 3, 3)
        return self.D @ e.transpose(1, 0, 2).reshape(-1, 3)

    def fit(self, V: np.ndarray, F: np.ndarray, *, dims: dict | None = None) -> tuple[np.ndarray, dict]:
        """Deform the template onto scan (``V`` (k, 3) cm, ``F``); returns (X (n, 3), figures).

        ``dims``: the tailoring dimensions (cm) of the scanned kimono, which
        give the stretch of the pieces :data:`SIZED_STRETCH` names; without
        them every stretch is measured on the fit.
        """
        import open3d as o3d  # noqa: PLC0415 (heavy)

        s = self.s
        V = np.asarray(V, float)
        F = np.asarray(F, np.int64)
        sized = self.stretch_of_dims(dims if s.sized_stretch else None)
        rows, hem_factor = self.key_row_stretch(dims)
        # the widths are the sizing's too: off with it (a tailor who strayed from the formulas)
        across = self.width_stretch(dims if s.sized_stretch else None)
        hem_len = self.hem_len * np.where(self.hem_held == "", hem_factor, self.held_factor(dims))
        # start: the template stretched to the scan's height above the floor
        # (both hems are worn just above it; the girths differ far less)
        floor = self.V[:, 1].min()
        X = self.V.copy()
        X[:, 1] = floor + (X[:, 1] - floor) * (V[:, 1].max() - floor) / (self.V[:, 1].max() - floor)
        scan_P, scan_N = V, vertex_normals(V, F)
        seg_a0, seg_b0 = scan_boundary_segments(
            V, F, min_length=s.min_hole_length, sigma=s.loop_smoothing, normals=scan_N
        )
        seg_a1, seg_b1 = scan_boundary_segments(
            V, F, min_length=s.min_hole_length, sigma=s.loop_smoothing, margin=1.0, normals=scan_N
        )
        seg_a = seg_a0 + s.boundary_margin * (seg_a1 - seg_a0)
        seg_b = seg_b0 + s.boundary_margin * (seg_b1 - seg_b0)
        wanted = [n for n in s.landmark_openings if n in self.openings]
        A_all = np.c_[self.V, np.ones(len(self.V))]
        # label the scan boundary by the nearest opening, fit an affine to the
        # labelled boundary, relabel: first the body's openings (the sleeves
        # differ most between sizes), then all
        body = [n for n in wanted if n in ("hem", "fold", "neck")]
        for names, dist in zip((body, wanted, wanted), s.label_distance, strict=True):
            label = label_segments(X, self.openings, [*names, "skirt_top"], seg_a, seg_b, dist)
            segs = {n: (seg_a[label == i], seg_b[label == i]) for i, n in enumerate(names)}
            found = [n for n in names if len(segs[n][0]) >= s.min_opening_segments]
            if not found:
                raise CorrespondError(
                    f"no scan boundary lies along any of the openings {names} "
                    "(a kimono has hem, fold and neckline)"
                )
            names = found
            idx = np.concatenate([self.openings[n] for n in names])
            for _ in range(s.affine_iterations):
                q = np.concatenate([closest_on_segments(X[self.openings[n]], *segs[n]) for n in names])
                ok = np.linalg.norm(q - X[idx], axis=1) <= dist
                M, *_ = np.linalg.lstsq(A_all[idx[ok]], q[ok], rcond=None)
                X = A_all @ M
        segs = opening_segments(
            seg_a0, seg_b0, seg_a1, seg_b1, label, names, margin=s.boundary_margin, margins=s.opening_margins
        )
        for need in ("hem", "fold", "neck"):
            if need in wanted and need not in names:
                raise CorrespondError(
                    f"no scan boundary lies along the {need} opening (a kimono has hem, fold and neckline)"
                )
        # where an opening narrows below what the scanner resolves (the ends of
        # a cuff slit, the top of the underarm gap), the scan is closed: those
        # template loop vertices have no boundary to go to
        parts = [self.openings[n][loop_gaps(X[self.openings[n]]) >= s.merge_gap] for n in names]
        if "neck" in names:
            k = names.index("neck")
            z = self.V[self.openings["neck"], 2]
            parts[k] = parts[k][self.V[parts[k], 2] >= z.min() + s.neck_back_reach]
        lm_idx = np.concatenate(parts)

        def landmarks(X, reject, N=None):
            """Targets of the landmark rows: the closest point on the opening's
            scan boundary, its offset along the normals ``N`` ((n, 3), the fit's)
            weighted by ``landmark_normal``; a vertex with none within
            ``reject`` stays where it is."""
            out = []
            for i, n in zip(parts, names, strict=True):
                q = closest_on_segments(X[i], *segs[n])
                far = np.linalg.norm(q - X[i], axis=1) > reject
                q[far] = X[i][far]
                if N is not None:
                    off = np.einsum("ij,ij->i", q - X[i], N[i])
                    q -= (1.0 - s.landmark_normal) * off[:, None] * N[i]
                out.append(q)
            return np.concatenate(out)

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(V.astype(np.float32)), o3d.core.Tensor(F.astype(np.uint32)))
        # every k-th scan vertex for the scan -> template pull (about one per
        # template vertex area is enough; ordered, so deterministic)
        step = max(1, len(scan_P) // (s.coverage_samples_per_vertex * len(self.V)))
        cov_P, cov_N = scan_P[::step], scan_N[::step]
        border_face = _border_faces(F, len(V))
        n = len(X)
        S = sp.csr_matrix((np.ones(len(lm_idx)), (np.arange(len(lm_idx)), lm_idx)), shape=(len(lm_idx), n))
        StWS = s.landmark_weight * (S.T @ S).tocsc() + s.hem_weight * self.Lh
        eye = sp.identity(n, format="csc")
        rest = None if self.uv is not None else self._rest(X)  # without UV: the affine start's shape
        log.info("correspond: openings %s found; %d landmarks", ",".join(names), len(lm_idx))
        t0 = time.perf_counter()
        wf = np.where(self.fold_kind == 1, s.ridge_weight, s.fold_weight)
        on_fold = wf > 0
        wf = wf[on_fold]
        nf = len(wf)
        Sf = sp.csr_matrix((wf, (np.arange(nf), self.fold_idx[on_fold])), shape=(nf, n))  # rows x weight
        cb_keys = ("kitake", "sodetsuke", "miyatsuguchi", "kurikoshi")
        cb_on = (
            s.centre_back_weight > 0
            and len(self.cb_upper) > 1
            and all(k in (dims or {}) and k in (self.template_dims or {}) for k in cb_keys)
        )
        StWS_cb = None
        if cb_on:
            # the bottom vertex is on the fold (a landmark already); the collar
            # band at the top goes with the collar's edge, which is no landmark
            # at the back: no row there
            cb_rows = np.flatnonzero(~self.cb_band)[1:]
            cb_idx = self.cb_upper[cb_rows]
            k = len(cb_idx)
            S1 = sp.csr_matrix((np.ones(k), (np.arange(k), cb_idx)), shape=(k, n))
            Sc = s.centre_back_weight * S1
            StWS_cb = s.centre_back_weight * (S1.T @ S1).tocsc()
            cb_start = float(np.linalg.norm(np.diff(X[self.cb_upper], axis=0), axis=1).sum())
        StWS_lm = StWS
        if nf:
            from scipy.spatial import cKDTree  # noqa: PLC0415

            scan_tree = cKDTree(V)
        for level, (ws, reject) in enumerate(zip(s.stiffness, s.reject, strict=True)):
            fold_on = nf > 0 and level >= len(s.stiffness) - s.fold_levels
            StWS = StWS_lm + (Sf.T @ sp.diags(1.0 / wf) @ Sf).tocsc() if fold_on else StWS_lm
            cb_level = cb_on and level < s.centre_back_levels
            if cb_level:
                StWS = StWS + StWS_cb
            # preconditioner of the level: the same system with the data blocks
            # replaced by the identity
            lu = splu((ws * self.L + eye + StWS).tocsc())
            for _ in range(s.iterations):
                ans = scene.compute_closest_points(o3d.core.Tensor(X.astype(np.float32)))
                C = ans["points"].numpy().astype(float)
                Nsc = ans["primitive_normals"].numpy().astype(float)
                bad = ~np.isfinite(Nsc).all(axis=1)  # degenerate scan triangles
                Nsc[bad] = 0.0
                # a closest point on the scan's border (a hole, an opening) says
                # only that the scan stops there (Amberg et al. 2007)
                on_border = border_face[np.minimum(ans["primitive_ids"].numpy(), len(F) - 1)] | bad
                Nt = self.vertex_normals(X)
                ok = np.linalg.norm(C - X, axis=1) <= reject
                ok &= (np.einsum("ij,ij->i", Nt, Nsc) > s.normal_dot) & ~on_border
                # each match pulls along the scan normal (and a little
                # tangentially), so a sleeve can slide to where its openings say
                nn = np.einsum("ij,ik->ijk", Nsc, Nsc)
                A = ok[:, None, None] * (nn + s.tangential * (np.eye(3) - nn))
                b = np.einsum("ijk,ik->ij", A, C)
                if s.coverage > 0:
                    rev, conf = self._coverage_pull(X, cov_P, cov_N, reject, step)
                    g = s.coverage * conf
                    A = A + g[:, None, None] * np.eye(3)
                    b = b + g[:, None] * (X + rev)
                A = A + s.damping * np.eye(3)
                b = b + s.damping * X
                if self.uv is not None:
                    rest = self._part_rest(X, sized, rows, across)
                rhs = ws * self._asap_rhs(X, *rest) + b + s.landmark_weight * (S.T @ landmarks(X, reject, Nt))
                rhs = rhs + s.hem_weight * self._hem_rhs(X, hem_len)
                if fold_on:
                    rhs = rhs + Sf.T @ self._fold_targets(X, scan_tree, V, s.fold_reach)[on_fold]
                if cb_level:
                    rhs = rhs + Sc.T @ self._centre_back_targets(X, dims, scene, cb_start)[cb_rows]
                X = self._solve_blocks(ws, StWS, A, rhs, X, lu)
            log.info(
                "correspond: stiffness level %d/%d (%g) done, %d iterations, %.1f s",
                level + 1, len(s.stiffness), ws, s.iterations, time.perf_counter() - t0,
            )  # fmt: skip
        ans = scene.compute_closest_points(o3d.core.Tensor(X.astype(np.float32)))
        dist = np.linalg.norm(ans["points"].numpy() - X, axis=1)
        final = landmarks(X, s.label_distance[-1])
        res = np.linalg.norm(X[lm_idx] - final, axis=1)
        off = np.cumsum([0] + [len(p) for p in parts])
        figures = {
            "openings": {
                n: {
                    "scan_boundary_cm": float(np.linalg.norm(segs[n][1] - segs[n][0], axis=1).sum()),
                    "template_loop_cm": loop_length(self.V[self.openings[n]]),
                    "landmark_residual_cm_mean": float(res[off[i] : off[i + 1]].mean()),
                }
                for i, n in enumerate(names)
            },
            "openings_used": names,
            # u, v; None: measured on the fit
            "sized_stretch": {
                self.group_name[g]: [None if np.isnan(r) else float(r) for r in sized[g]]
                for g in np.flatnonzero(~np.isnan(sized).all(axis=1))
            },
            # cm below each piece's fold, per piece family; None: not used
            "key_rows_cm": None if self._key_row_knots(dims) is None else key_row_depths(dims),
            "landmarks": int(len(lm_idx)),
            # each held line, both sides: the length the sizing gives it and the fit's
            "held_lines_cm": self._held_lengths(X, hem_len),
            "surface_distance_cm": _stats(dist),
            "edge_stretch": _edge_stretch(self.V, X, self.F),
        }
        return X, figures

    def _held_lengths(self, X: np.ndarray, hem_len: np.ndarray) -> dict:
        """Per held line (``hem_held``): its target length (``hem_len``, cm,
        summed over its edges) and the length of those edges on ``X``."""
        i, j = self.hem_ij
        got = np.linalg.norm(X[i] - X[j], axis=1)
        return {
            str(name): {"target": float(hem_len[on].sum()), "fitted": float(got[on].sum())}
            for name in np.unique(self.hem_held[self.hem_held != ""])
            for on in [self.hem_held == name]
        }


def _chains(E: np.ndarray) -> list[np.ndarray]:
    """Vertex chains ((k,) int each, in order) of edges ``E`` ((e, 2) int) that form open paths."""
    adj: dict = {}
    for a, b in E:
        adj.setdefault(int(a), []).append(int(b))
        adj.setdefault(int(b), []).append(int(a))
    seen, out = set(), []
    for start in sorted(v for v, nb in adj.items() if len(nb) == 1):
        if start in seen:
            continue
        chain, prev, cur = [start], -1, start
        seen.add(start)
        while True:
            nxt = [v for v in adj[cur] if v != prev]
            if not nxt:
                break
            prev, cur = cur, nxt[0]
            chain.append(cur)
            seen.add(cur)
        out.append(np.asarray(chain, np.int64))
    return out


def _rotations(S: np.ndarray, iterations: int = 6) -> np.ndarray:
    """Closest rotation to each of ``S`` ((m, 3, 3)): the polar factor by scaled
    Newton iterations (Higham 1986). On 25 k near-rotations, 6 iterations take
    25 ms against 65 ms for batched SVD (medians of 7) and agree to 1e-14. Matrices with
    det <= 0 (a reflection) get the SVD with the sign fixed."""
    Y = np.array(S, dtype=float)
    det = np.einsum("mi,mi->m", Y[:, :, 0], np.cross(Y[:, :, 1], Y[:, :, 2]))
    good = det > 1e-12 * np.einsum("mij,mij->m", Y, Y) ** 1.5
    Yg = Y[good]
    for _ in range(iterations):
        c0, c1, c2 = Yg[:, :, 0], Yg[:, :, 1], Yg[:, :, 2]
        cof = np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=2)
        d = np.einsum("mi,mi->m", c0, cof[:, :, 0])
        inv_t = cof / d[:, None, None]  # Y^-T
        g = np.sqrt(np.sqrt(np.einsum("mij,mij->m", inv_t, inv_t) / np.einsum("mij,mij->m", Yg, Yg)))
        Yg = 0.5 * (g[:, None, None] * Yg + inv_t / g[:, None, None])
    R = np.empty_like(Y)
    R[good] = Yg
    if (~good).any():
        U, _, Vt = np.linalg.svd(Y[~good])
        U[:, :, 2] *= np.linalg.det(U @ Vt)[:, None]  # no reflections
        R[~good] = U @ Vt
    return R


def _border_faces(F: np.ndarray, n: int) -> np.ndarray:
    """(m,) bool: faces with a vertex on a boundary edge."""
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    key = E[:, 0] * n + E[:, 1]
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    border_v = np.zeros(n, bool)
    border_v[E[cnt[inv.ravel()] == 1].ravel()] = True
    return border_v[F].any(axis=1)


def _stats(x: np.ndarray) -> dict:
    return {"mean": float(x.mean()), "p95": float(np.percentile(x, 95)), "max": float(x.max())}


def _edge_stretch(V0: np.ndarray, X: np.ndarray, F: np.ndarray) -> dict:
    """Length ratio of every template edge, corresponded / template."""
    E = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)
    r = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1) / np.linalg.norm(V0[E[:, 0]] - V0[E[:, 1]], axis=1)
    p5, med, p95 = np.percentile(r, [5, 50, 95])
    return {"p5": float(p5), "median": float(med), "p95": float(p95)}


def correspond(
    template_V,
    template_F,
    face_part,
    part_names,
    V,
    F,
    *,
    uv=None,
    settings=None,
    dims=None,
    template_dims=None,
    centre_back=None,
    edge_sets=None,
):
    """One call: the template's vertices ((n, 3), cm) on scan ``V``, ``F`` and the
    figures; ``dims``, ``template_dims`` (cm), ``centre_back`` (the template's
    着丈 edge set) and ``edge_sets`` as in :class:`Corresponder`."""
    co = Corresponder(
        template_V,
        template_F,
        face_part,
        part_names,
        uv,
        settings=settings,
        template_dims=template_dims,
        centre_back=centre_back,
        edge_sets=edge_sets,
    )
    return co.fit(V, F, dims=dims)


def run(registered_ply, template_dir, out_ply, out_json, *, body=None, sizing=None, **settings) -> dict:
    """Stage ``correspond_scan``: registered scan (cm, template frame) -> the
    template's vertices on it (PLY in the template's vertex order, cm) + figures JSON.

    ``body``: the measurements (cm) the scanned kimono was tailored for; its
    tailoring dimensions (:func:`kimono_pipeline.sizing.tailoring_dimensions`
    with ``sizing``: ``bolt_width``, ``formulas``) give the pieces' stretch.

    Raises :class:`CorrespondError` naming the file when an opening is missing
    or the fit stays far from the scan; nothing is written then.
    """
    from .io import load_template, round_floats, write_json, write_ply  # noqa: PLC0415
    from .manifest import load_ply  # noqa: PLC0415

    _, V, F = load_ply(registered_ply, CorrespondError)
    t = load_template(template_dir)
    TV, TF, fp, names, uv = t["V"], t["F"], t["face_part"], t["part_names"], t["uv_corners"]
    max_mean = settings.pop("max_surface_distance", 0.5)
    dims = None
    if body is not None:
        from .sizing import body_dimensions  # noqa: PLC0415

        dims = body_dimensions(body, **(sizing or {}))
    try:
        X, fig = correspond(
            TV,
            TF,
            fp,
            names,
            V,
            F,
            uv=uv,
            settings=CorrespondSettings(**settings),
            dims=dims,
            template_dims=t["dims"],
            centre_back=t.get("edges_kitake"),
            edge_sets={k[6:]: v for k, v in t.items() if k.startswith("edges_")},
        )
    except CorrespondError as exc:
        raise CorrespondError(f"{registered_ply}: {exc}") from None
    if fig["surface_distance_cm"]["mean"] > max_mean:
        raise CorrespondError(
            f"{registered_ply}: the fitted template stays {fig['surface_distance_cm']['mean']:.2f} cm "
            f"from the scan on average (at most {max_mean} cm): not this garment"
        )
    fig["unit"] = "cm"
    fig["vertices"] = int(len(X))
    # float32 on disk, like every PLY here; rounded so that reruns are byte-identical
    write_ply(out_ply, np.round(X, 5), TF, comment="corresponded: template topology on the scan; units: cm")
    write_json(out_json, round_floats(fig, 6))
    return fig
