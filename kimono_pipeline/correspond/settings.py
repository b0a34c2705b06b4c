"""The correspondence's settings and the garment facts it holds to (openings,
held lines, sized stretch)."""

from __future__ import annotations

from dataclasses import dataclass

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
    #: the range samples' (:func:`kimono_pipeline.synthetic.scanner._sample_colors`) the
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
    #: and 身八つ口, and 振り changes only with 袖付 (docs/tailoring.md 0, 2.6), and a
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
    #: :mod:`kimono_pipeline.synthetic.mannequin`):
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
