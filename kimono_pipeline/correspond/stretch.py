"""The rest shape of :class:`~kimono_pipeline.correspond.solver.Corresponder`: the
template stretched per piece along and across the bolt, from the scan's tailoring
dimensions where they give it (:data:`~kimono_pipeline.correspond.settings.SIZED_STRETCH`,
the key rows, the widths) and from the current fit elsewhere. A part of
``Corresponder`` (a base class of it).
"""

from __future__ import annotations

import numpy as np

from ..errors import CorrespondError
from ..mesh.rows import KEY_ROW_PIECES, key_row_depths, key_row_knots
from ..mesh.topology import edge_slots
from .settings import SIZED_STRETCH


class RestShape:
    """The per-face rest shape of :class:`~kimono_pipeline.correspond.solver.Corresponder`:
    the stretch of the template's pieces along and across the bolt.

    A base class of ``Corresponder``, not used alone: it has no constructor of
    its own, and its methods read the arrays ``Corresponder.__init__`` sets
    (the stretch groups, key rows and panels of
    :class:`~kimono_pipeline.correspond.lines.GarmentLines`).
    """

    def _jacobian(self, X: np.ndarray) -> np.ndarray:
        return edge_slots(X, self.F)[:, 1:].transpose(0, 2, 1) @ self.duv_inv  # (m, 3, 2)

    def stretch_of_dims(self, dims: dict | None) -> np.ndarray:
        """The stretch of each stretch group that the scan's tailoring dimensions give.

        Parameters
        ----------
        dims : dict or None
            The scan's tailoring dimensions, name -> cm.

        Returns
        -------
        (g, 2) float
            Per stretch group (``group_name``), the stretch across (u) and along
            (v) the bolt, scan over template (:data:`SIZED_STRETCH`); NaN where
            they give none, and everywhere without ``dims``, template dimensions
            or UV. Without UV, (0, 2).

        Raises
        ------
        CorrespondError
            ``dims`` or the template's dimensions lack one that
            :data:`SIZED_STRETCH` names.
        """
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
        """The stretch along the bolt that the key rows give the upper body and the sleeves.

        Each interval between two key rows (:func:`key_row_depths`) takes the
        length the tailoring gives it, and the rows inside it share that evenly.

        Parameters
        ----------
        dims : dict or None
            The scan's tailoring dimensions, name -> cm.

        Returns
        -------
        faces : (m,) float
            Factor on each face's stretch along the bolt, 1 off those pieces,
            below the lowest key row and without ``dims``; normalised to an
            area-weighted mean of 1 over each stretch group, whose own stretch
            stays as it was (measured on the fit, or sized).
        hems : (k,) float
            Factor on each held-length edge's template length (``hem_len``,
            :meth:`_init_hems`): the 身八つ口's body side and the sleeve's
            openings share their lengths out so too.

        Raises
        ------
        RowsError
            ``dims`` without a dimension the key rows need.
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

        Parameters
        ----------
        dims : dict or None
            The scan's tailoring dimensions, name -> cm.

        Returns
        -------
        (m,) float
            The u stretch, NaN off those faces, or everywhere without ``dims``,
            template dimensions, UV or key rows, or with
            :attr:`CorrespondSettings.widths` off.

        Raises
        ------
        CorrespondError
            ``dims`` or the template's dimensions lack one of the widths.
        RowsError
            ``dims`` without a dimension the key rows need.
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
        not NaN. One stretch per group: a stretch that varies within a group
        follows the fit's own errors.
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
        dp = edge_slots(X, self.F)
        return dp, np.einsum("mk,mki,mki->m", self.w, dp, dp)
