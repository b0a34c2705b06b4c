"""The correspondence's settings and the garment facts it holds to.

:class:`CorrespondSettings` holds the options of
:class:`~kimono_pipeline.correspond.solver.Corresponder`; :data:`OPENINGS`,
:data:`HELD_LINES` and :data:`SIZED_STRETCH` name the garment's openings, the lines
whose length the tailoring gives, and the pieces whose stretch it gives.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The garment's openings, as :func:`~kimono_pipeline.correspond.openings.template_openings`
#: names the template's boundary loops (its eighth loop, ``skirt_top``, lies under the
#: ohashori fold and is never a landmark).
OPENINGS = ("hem", "fold", "neck", "cuff_L", "cuff_R", "underarm_L", "underarm_R")

#: Lines of the cloth whose length the tailoring gives but the scan's smooth surface
#: does not show (:attr:`CorrespondSettings.held_dimensions`). Name -> (the line's
#: length, cm, as a function of the tailoring dimensions; the dimensions whose edge
#: sets are measured along it first and are not part of it). 衿肩あき: the back
#: neckline, on a rounded scan edge; 肩幅 less 衿肩あき: the shoulder fold from the
#: neck slit's end to the armhole seam; 袖付: the armhole seam.
HELD_LINES = {
    "erikata_aki": (lambda d: d["erikata_aki"], ()),
    "katahaba": (lambda d: d["katahaba"] - d["erikata_aki"], ("erikata_aki",)),
    "sodetsuke": (lambda d: d["sodetsuke"], ()),
}

#: Stretch groups whose stretch the scan's tailoring dimensions give: a piece of
#: another size is the same rectangle cut to that size. Rows: part-name prefix;
#: group (None: any; "skirt": the hem's component; "": the upper body above the
#: ohashori band); the dimensions across the bolt (u) and along it (v; none:
#: measured on the fit). The group's stretch is the ratio of their sums, scan over
#: template. The sleeve is sodehaba wide and 2 x sodetake long, the okumi okumihaba
#: wide and the body's length; the skirt's panel is maehaba wide in front and
#: ushirohaba at the back; the collar is 2 x erihaba wide (its length follows the
#: neckline); the upper body is katahaba wide at the shoulder, where the sleeve is
#: sewn on. The upper body's length and the ohashori band ("band") change with
#: several dimensions at once, so their stretch is measured on the fit. This holds
#: when the kimono was cut to the sizing formulas, as the virtual tailor cuts them;
#: :attr:`CorrespondSettings.sized_stretch` turns it off.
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
    """Options of :class:`~kimono_pipeline.correspond.solver.Corresponder`.

    The stage ``correspond_scan`` takes them from config.yaml ``correspond:``; the
    others keep these defaults. Lengths are cm in the template frame unless an
    entry says otherwise; a weight is relative to a scan match's, which is 1. A
    "level" is one stiffness level of the fit (``stiffness``). What the defaults
    give over the shipped scans is in docs/results.md. The measurements behind
    the values are in docs/method/correspond.md, the values tried and not kept in
    docs/decisions.md.

    The settings that follow the scanner's reconstruction (``merge_gap``,
    ``boundary_margin``, ``opening_margins``, ``ridge_offset``, ``loop_smoothing``)
    were measured on the virtual scanner's 13 scans (1 mm noise, depth-8 Poisson
    trimmed 0.5 cm from its samples). The same values are used for every scanner
    (a user does not tune them); re-checked on the other profiles
    (benchmarks/scan_variants.py's ``profile_*`` cases, the shipped mid_tall and
    short_round: docs/method/scans.md) they give means within 1 mm of the
    virtual scans' but for the phone's (+1.58 mm), and short_round's 衽幅 is
    1.99 % off where the virtual scans stay within 0.98 %: a margin that follows
    the scanner, not yet measured from the scan itself.

    Parameters
    ----------
    stiffness : tuple of float
        Weight of the rest-shape (ASAP) term per level, stiff to soft; one level
        per entry. Stiff first, so that the template follows the scan as a whole
        before its parts move. Too soft at the end, the surface slides where the
        scan has no anchor.
    iterations : int
        Match-and-solve iterations per level.
    reject : tuple of float
        cm per level (as many as ``stiffness``): scan matches, scan -> template
        pulls and landmark targets farther than this are dropped.
    normal_dot : float
        Smallest dot product of the template's and the scan's normals for a match
        or a scan -> template pull: the front of a sleeve does not match its back.
    tangential : float
        Weight of a match's tangential part (0: point-to-plane). A closest point a
        little off the vertex would pull it along the surface, where nothing says
        it should go.
    landmark_weight : float
        Weight of the opening landmarks' rows.
    landmark_normal : float
        Share of a landmark's offset along the fit's normal that pulls (1: the
        whole offset to the scan's edge; 0: along the surface only). A scanned
        open edge curls in: it says where the cloth ends along the surface, and
        the surface beside it how far out the cloth lies.
    landmark_openings : tuple of str
        The openings (of :data:`OPENINGS`) that are landmarks. Hem, fold and
        neckline, when named, must be found on the scan.
    part_stretch_range : tuple of float
        (low, high): clamp of a stretch group's stretch along and across the bolt
        where it is measured on the fit (needs UV).
    ohashori_band_top : float
        cm, template height (y): where the ohashori's outer layer meets the
        bodice on the base template. The body's faces below it form stretch
        groups of their own: the band changes its height between sizes far more
        than the bodice above it. The sleeves are not split.
    merge_gap : float
        cm: where an opening is narrower than this
        (:func:`~kimono_pipeline.correspond.openings.loop_gaps`), the scan counts
        it as closed and its loop vertices there are no landmarks. The scanner's
        reconstruction is trimmed 0.5 cm from its samples, so a gap under about
        1 cm closes.
    damping : float
        Weight of every vertex's pull to where it is.
    cg_rtol : float
        Relative tolerance of each conjugate-gradient solve.
    cg_maxiter : int
        Iteration limit of each conjugate-gradient solve.
    coverage : float
        Weight of the scan -> template pull (0: off): each scan point pulls the
        template at its closest point, which moves template edges out to where
        the scan continues (a sleeve's bottom fold, whose normal no scan point
        beside it shares). A weaker pull corresponds the scans slightly better
        but makes a worse library.
    coverage_points : float
        Scan points per template vertex (summed barycentric weight) at which the
        pull is fully trusted; fewer weaken it in proportion.
    coverage_samples_per_vertex : int
        Scan points used for the pull per template vertex (every k-th scan vertex,
        in order, so the choice is deterministic).
    scale_range : tuple of float
        (low, high): clamp of the per-face scale the ASAP term allows beyond the
        rest shape's stretch, on faces off the openings. (1, 1) makes it an ARAP
        term: the rest shape gives the pieces' stretch, and a free scale follows
        the fit's own errors.
    opening_scale_range : tuple of float
        The same on faces with a vertex on an opening: a hemmed edge keeps its
        piece's stretch.
    loop_smoothing : float
        cm: sigma of the Gaussian that smooths each scan boundary loop along its
        arc length (a trimmed boundary zig-zags by a few mm).
    boundary_margin : float
        cm: how far beyond the scanned open edge, along the scan's surface, an
        opening's landmarks lie (openings not in ``opening_margins``). A scan's
        open edge ends short of the cloth's edge: the reconstruction is trimmed
        back to its samples, which thin out where the cloth turns away.
    opening_margins : tuple of (str, float)
        (opening, cm) pairs, or a mapping: openings whose scanned edge lies
        otherwise than ``boundary_margin`` says. On the shipped scans the hem's
        scanned edge runs on 0.2-1 mm past the true hem (the reconstruction goes
        on past its last samples), hence 0; the ohashori fold's edge, where the
        cloth turns away from the views, ends 1-2 mm short of the true one at the
        sides and 2.5-5 mm at the centre back and front, hence 1.5 mm.
    affine_iterations : int
        Closest-point iterations of the affine start per labelling round.
    min_hole_length : float
        cm: scan boundary loops shorter than this are ignored.
    label_distance : tuple of float
        cm per labelling round of the affine start (the body's openings; all; all
        again): scan boundary farther than this from every opening is a hole. The
        last one also bounds the final landmark residuals.
    min_opening_segments : int
        An opening with fewer labelled scan boundary segments is not seen.
    fold_weight : float
        Weight of the rows on the sleeves' bottom folds (袖下) and sewn edges (0:
        off; needs UV). The scan loses the bottom fold (a hole runs along each
        sleeve's bottom), so no match holds it and the sleeve would come out short
        along the bolt. Each fold vertex not on an opening is pushed out along the
        fold's direction (from the midpoint of its two vertices ``fold_inset`` cm
        up the bolt, inside the sleeve, through the vertex) to the scan's extreme
        in that direction among the scan points within ``fold_reach``, plus
        ``fold_round`` x half the sheets' distance at the inset (a fold of two
        sheets closes in a half circle); never inward.
    sleeve_seam_fold : bool
        The same rows on the sleeve's sewn outer edge below the cuff (袖口下), which
        the scan loses too; the inset vertices lie ``fold_inset`` cm across the
        bolt, on the front and the back sheet.
    seam_round : float
        ``fold_round`` of the sewn edge: its two sheets meet at a seam, not round
        a fold.
    fold_levels : int
        The fold and ridge rows act in this many last (softest) levels.
    fold_inset : float
        cm along the bolt from the bottom fold (across it from the sewn edge) to
        the inset vertices that give the fold's outward direction.
    fold_reach : float
        cm: the scan points within this of a fold or ridge vertex give its extreme.
    fold_round : float
        Share of half the sheets' distance by which the bottom fold lies beyond the
        scan's extreme (1: a half circle).
    ridge_weight : float
        Weight of the rows on the sleeves' top folds (袖山; 0: off; needs UV). The
        two sheets meet at a sharp ridge, which the reconstruction rounds off, and
        the sleeve, a flat bag, slides freely up and down in its own plane, so its
        height is its top fold's. Each top-fold vertex not on an opening is held
        at the scan's extreme along the fold's outward direction (from the
        midpoint of its two vertices ``ridge_inset`` cm down the bolt either side)
        within ``fold_reach``, plus ``ridge_offset``.
    ridge_inset : float
        cm along the bolt from the top fold to its two inset vertices.
    ridge_offset : float
        cm beyond the scan's ridge (negative: inside it) at which the top fold is
        held. The rows do not take the fold all the way, so it comes out a little
        low. A larger offset lifts the sleeves that already sit high: with 0.3,
        1.80 / 4.36 mm, but M_long_arm 2.52-2.55 mm against 2.46, over its test's
        bound.
    hem_openings : tuple of str
        Openings whose edges keep the template's lengths (shared out between the
        key rows, see ``key_rows``), with weight ``hem_weight``: the sizing gives
        every size the same 袖口 and 身八つ口, 振り changes only with 袖付
        (docs/tailoring.md 0, 2.6), and a hemmed edge neither stretches nor
        gathers. Where the scan closes an opening's narrow end, the data would
        pull those edges in.
    hem_weight : float
        Weight of the rows that hold edges at a length: the hemmed openings, the
        collar band and the held lines.
    hold_collar_band : bool
        The collar band's centre back (erihaba's edge set: the collar is a strip
        folded in half, 3 寸 wide in every size) keeps its template length too,
        with ``hem_weight`` (needs the centre back and the template's
        dimensions). Pulled at its top by the neckline and held nowhere along the
        smooth back, it would stretch.
    held_dimensions : tuple of str
        Lines of :data:`HELD_LINES` held at the length the scan's sizing gives
        them, on both sides of the garment, with ``hem_weight`` (needs the
        template's edge sets and dimensions, the scan's dimensions and
        ``sized_stretch``). The scan's surface does not show where they lie: the
        衿肩あき corners lie on the neck opening's rounded scan edge, the armhole
        seam and its top on the shoulder fold on a smooth surface. With the three
        held, no scan has a dimension more than 1 % off (1.82 / 4.38 mm); with
        none held, and the back of the neckline no landmark, 7 of the 13 scans
        have one (1.87 / 4.59 mm). The held dimensions measure the hold; the 11
        others are 0.28 / 0.98 % off, mean / max
        (``benchmarks/correspond_report.py``).
    neck_back_reach : float
        cm: neckline vertices this close to the back of the neck loop (its
        smallest template z) are no landmarks; 0: the whole neckline is. Where
        the collar stands close to the dress form's neck, the scan's edge at the
        back need not be the collar's. On the shipped scans it lies within
        2.7 mm of the true edge between the 衿肩あき corners (up to 5.3 mm at the
        rounded corners), and with the back neckline held (``held_dimensions``)
        the corners no longer slide along the rounded edge: 0 gives 1.82 /
        4.38 mm against 1.87 / 4.54 for 2.5.
    centre_back_weight : float
        Weight of the rows on the centre back's 着丈 line (0: off; needs the
        scan's and the template's dimensions and the centre back). The back is
        smooth, so nothing on its surface says where along the back the cloth
        lies. The rows hold the template's 着丈 line above the fold and below the
        collar band (which goes with the neckline), at the arc lengths that make
        the whole line 着丈 long (:meth:`Corresponder._centre_back_targets`).
    centre_back_hidden : float
        cm of the skirt's centre back line under the ohashori fold, which no scan
        point sees: it keeps the template's length sized by 着丈.
    centre_back_levels : int
        The 着丈 rows act in this many first (stiffest) levels, where the stiff
        ASAP term carries the back with the line; held in the soft levels too,
        the line moves alone and drags the back neckline. With 3 or 5 levels
        petite_7AP's p95 is 4.90-4.94 mm, against 4.80 with 2.
    centre_back_reach : float
        Share of 着丈 by which the line above the fold may grow or shrink from
        where the affine start put it: a scan filed under another body's
        measurements is not stretched to that body's 着丈 (the library's check
        then rejects it).
    sized_stretch : bool
        The pieces' stretch from the scan's tailoring dimensions
        (:data:`SIZED_STRETCH`) when :meth:`Corresponder.fit` is given them;
        False: measured on the fit, for a tailor who strayed from the formulas.
        False also turns ``widths`` and ``held_dimensions`` off.
    key_rows : bool
        With the scan's dimensions, the rows of the upper body and the sleeves
        between their key rows (:func:`~kimono_pipeline.mesh.rows.key_row_depths`)
        take the length the tailoring gives them
        (:meth:`Corresponder.key_row_stretch`), in the rest shape, along the
        hemmed openings and in the centre back's targets. A kimono for a body
        under 150 cm has a shorter 袖付 and 衽下がり but the same 身八つ口 and 袖口,
        so its rows are not the template's rows scaled.
    widths : bool
        With the scan's dimensions, the body panels' stretch across the bolt
        comes face by face from the tailoring's widths
        (:meth:`Corresponder.width_stretch`) instead of one ratio per piece (肩幅
        above the skirt, 前幅 + 後幅 in it): beside the centre back the 衿肩あき and
        the collar keep their width in every size, so the back's sides take all
        of its change. Needs ``key_rows`` and ``sized_stretch``.
    """

    stiffness: tuple = (300.0, 100.0, 30.0, 10.0, 3.0)
    iterations: int = 6
    reject: tuple = (3.0, 3.0, 2.5, 2.0, 1.5)
    normal_dot: float = 0.5
    tangential: float = 0.0
    landmark_weight: float = 10.0
    landmark_normal: float = 0.0
    landmark_openings: tuple = OPENINGS
    part_stretch_range: tuple = (0.8, 1.25)
    ohashori_band_top: float = 100.5
    merge_gap: float = 1.2
    damping: float = 0.01
    cg_rtol: float = 1e-6
    cg_maxiter: int = 200
    coverage: float = 0.8
    coverage_points: float = 2.0
    coverage_samples_per_vertex: int = 2
    scale_range: tuple = (1.0, 1.0)
    opening_scale_range: tuple = (1.0, 1.0)
    loop_smoothing: float = 0.5
    boundary_margin: float = 0.1
    opening_margins: tuple = (("hem", 0.0), ("fold", 0.15))
    affine_iterations: int = 10
    min_hole_length: float = 5.0
    label_distance: tuple = (3.0, 8.0, 3.0)
    min_opening_segments: int = 10
    fold_weight: float = 10.0
    sleeve_seam_fold: bool = True
    seam_round: float = 0.5
    fold_levels: int = 5
    fold_inset: float = 6.0
    fold_reach: float = 2.5
    fold_round: float = 1.0
    ridge_weight: float = 10.0
    ridge_inset: float = 1.0
    ridge_offset: float = 0.2
    hem_openings: tuple = ("cuff_L", "cuff_R", "underarm_L", "underarm_R")
    hem_weight: float = 1000.0
    hold_collar_band: bool = True
    held_dimensions: tuple = ("erikata_aki", "katahaba", "sodetsuke")
    neck_back_reach: float = 0.0
    centre_back_weight: float = 10.0
    centre_back_hidden: float = 2.5
    centre_back_levels: int = 2
    centre_back_reach: float = 0.03
    sized_stretch: bool = True
    key_rows: bool = True
    widths: bool = True
