"""Tolerances and physical constants, in one place (units: cm unless stated)."""

#: One kujira-jaku shaku (鯨尺 1尺) in cm; 1 sun = SHAKU / 10, 1 bu = SHAKU / 100.
SHAKU = 37.88
SUN = SHAKU / 10.0
BU = SHAKU / 100.0

#: Standard narrow bolt (反物) width and length, cm (docs/tailoring.md 3.1).
BOLT_WIDTH = 37.88
BOLT_LENGTH = 1250.0

#: Seam allowances (縫い代), cm (docs/tailoring.md 3.2, 3.3).
SA_SENUI = 3 * BU  # back seam, 3分
SA_HEM = 2.0  # hem turn-up (裾くけ代)
SA_SLEEVE_BOTTOM = 2.3  # sleeve bottom seam (袖底)
SA_SODETSUKE = 0.8 * SUN / 2  # sleeve attachment allowance, each side of the sleeve
SA_SODEGUCHI = 0.8 * SUN / 2  # sleeve opening allowance (unlined: 8分 in total)
SA_HALF_STRIP = 1.2  # allowance on the cut edge of a half-width strip (3分)

#: Relative tolerance for "a measured dimension equals its tailoring value".
DIMENSION_RTOL = 0.005

#: An edge set measured on the template may differ this much (relative) from the
#: template's own tailoring dimension: the grid lines of the shipped template
#: reach 0.13 % at worst (衿肩明き follows the curved collar seam); a line drawn
#: one row or column off is several per cent out.
EDGE_SET_TEMPLATE_RTOL = 0.002

#: Accepted range of per-triangle singular values of the UV->3D map.
STRETCH_RANGE = (0.9, 1.1)
STRETCH_AREA_FRACTION = 0.95

#: Millimetres per centimetre (raw scans are in mm).
MM_PER_CM = 10.0
