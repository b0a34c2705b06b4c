"""Body measurements -> tailoring dimensions (仕立て寸法), all in cm.

The default formula set is the one of docs/tailoring.md 2.6
("standard dimensions + body deltas"); every formula names its source. The
alternatives of sections 2.1-2.5 can be picked per dimension with
``formulas={"kitake": "height_minus_26", ...}`` (``config.yaml: sizing.formulas``).

Examples
--------
>>> dims = tailoring_dimensions(height=158, bust=83, waist=64, hip=91, yuki=65)
>>> round(dims["ushirohaba"], 2)
28.75
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields

from ..errors import SizingError
from ..io import write_json
from .constants import BOLT_WIDTH, BU, SA_SENUI, SA_SODEGUCHI, SA_SODETSUKE, SUN

#: Names of the tailoring dimensions, in the order they are reported.
DIMENSION_NAMES = (
    "mitake",
    "kitake",
    "ohashori",
    "yuki",
    "katahaba",
    "sodehaba",
    "sodetake",
    "sodetsuke",
    "sodeguchi",
    "sode_marumi",
    "miyatsuguchi",
    "maehaba",
    "ushirohaba",
    "okumihaba",
    "aizumahaba",
    "dakihaba",
    "tsumashita",
    "okumisagari",
    "erikata_aki",
    "kurikoshi",
    "erihaba",
    "tomoeri_take",
)

#: Realistic adult ranges of the body measurements (cm). Outside them the
#: formulas (made for adult women's standard sizes) are not meant to hold.
BODY_LIMITS = {
    "height": (135.0, 185.0),
    "bust": (65.0, 130.0),
    "waist": (50.0, 120.0),
    "hip": (75.0, 130.0),
    "yuki": (50.0, 80.0),
    "neck": (28.0, 45.0),
}

#: Minimum seam allowance left at the side seam (脇縫い), 5分, cm.
SA_WAKI_MIN = 5 * BU
#: Minimum ease of the wrap (2 後幅 + 前幅 + 衽幅 - hip): kimonolife suri-saizu1
#: asks about 4 cm; below 3 cm the 上前 no longer reaches the side seam.
MIN_WRAP_EASE = 3.0
#: A bolt wider than this is "wide" and flagged (standard 1尺 = 37.88 cm).
WIDE_BOLT_THRESHOLD = 38.5

#: The formulas each dimension can be computed with, by name (config.yaml
#: ``sizing.formulas``); the first one is the default.
FORMULAS = {
    "mitake": ("height", "height_plus_5"),
    "kitake": ("ratio_083", "ratio_080", "height_minus_26"),
    "yuki": ("measured_or_04h_plus_2", "04h_plus_2"),
    "yuki_split": ("kimonodaijiten", "kotaro", "so_bien"),
    "sodetake": ("standard", "third_height_minus_2", "ratio_03"),
    "maehaba": ("hip4_plus_1", "kotaro"),
    "dakihaba": ("bust4_plus_2", "bust4_plus_1", "maehaba_minus_4bu"),
    "tsumashita": ("half_height", "half_height_plus_3", "half_height_minus_2"),
}


@dataclass(frozen=True)
class Body:
    """Body measurements of the wearer, cm.

    Parameters
    ----------
    height, bust, waist, hip : float
        Height and the bust, waist and hip girths, cm.
    yuki : float, optional
        Measured 裄 (C7 -> shoulder -> wrist, arm lowered 45°), cm; the sizing
        derives it from the height when None.
    neck : float, optional
        Neck girth, cm; the sizing's standard 衿肩あき is used when None.
    """

    height: float
    bust: float
    waist: float
    hip: float
    yuki: float | None = None
    neck: float | None = None

    def as_dict(self) -> dict:
        """The measurements given, ``{name: cm}`` (``yuki`` and ``neck`` left out when None).

        Returns
        -------
        dict
            ``{name: cm}``, the keyword arguments of :func:`tailoring_dimensions`.
        """
        return {k: v for k, v in self.__dict__.items() if v is not None}

    @classmethod
    def from_mapping(cls, body) -> Body:
        """The body of a mapping such as a config body or a manifest row.

        Parameters
        ----------
        body : mapping
            Holds the :data:`MEASUREMENTS` (cm) as numbers or numeric strings; other
            keys (``name``, ``id``) and measurements that are None are left out.

        Returns
        -------
        Body
        """
        return cls(**{k: float(body[k]) for k in MEASUREMENTS if body.get(k) is not None})


#: The measurements of a :class:`Body`, in order (cm).
MEASUREMENTS = tuple(f.name for f in fields(Body))
#: Those every body needs (the rest have sizing defaults).
REQUIRED = tuple(f.name for f in fields(Body) if f.default is MISSING)
#: Those the scan manifest gives for the body each scanned kimono was tailored for
#: (the neck girth is left to the sizing's default there).
SCANNED = tuple(m for m in MEASUREMENTS if m != "neck")


def _check_body(body: Body) -> None:
    for name, (lo, hi) in BODY_LIMITS.items():
        value = getattr(body, name)
        if value is None:
            continue
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise SizingError(f"body measurement {name}={value!r} is not a finite number")
        if not lo <= value <= hi:
            raise SizingError(
                f"body measurement {name}={value:g} cm is outside the realistic adult "
                f"range [{lo:g}, {hi:g}] cm"
            )
    if body.waist > body.hip:
        raise SizingError(f"waist={body.waist:g} cm exceeds hip={body.hip:g} cm")


def _pick(formulas: dict, name: str) -> str:
    choice = formulas.get(name, FORMULAS[name][0])
    if choice not in FORMULAS[name]:
        raise SizingError(f"formula for {name!r} must be one of {list(FORMULAS[name])}, got {choice!r}")
    return choice


def tailoring_dimensions(
    *,
    height: float,
    bust: float,
    waist: float,
    hip: float,
    yuki: float | None = None,
    neck: float | None = None,
    formulas: dict | None = None,
    bolt_width: float = BOLT_WIDTH,
) -> dict:
    """Tailoring dimensions of a women's kimono for one body.

    Parameters
    ----------
    height, bust, waist, hip : float
        Body measurements, cm.
    yuki : float, optional
        Measured 裄 (C7 -> shoulder -> wrist, arm lowered 45°), cm.
    neck : float, optional
        Neck girth, cm (drives 衿肩あき).
    formulas : dict, optional
        Alternative formula per dimension, see :data:`FORMULAS`.
    bolt_width : float
        Usable bolt width, cm. A width above :data:`WIDE_BOLT_THRESHOLD` is
        reported as ``wide_bolt`` and lets a hip above the standard limit be
        served by wider back and front panels.

    Returns
    -------
    dict
        ``{name: cm}`` for every name of :data:`DIMENSION_NAMES`, plus
        ``bolt_width`` (cm), ``wrap_ease`` (cm) and ``wide_bolt`` (bool).

    Raises
    ------
    SizingError
        Body outside :data:`BODY_LIMITS`, an unknown formula name, or a body
        that needs more bolt width than ``bolt_width`` gives.
    """
    body = Body(height, bust, waist, hip, yuki, neck)
    _check_body(body)
    formulas = dict(formulas or {})
    unknown = set(formulas) - set(FORMULAS)
    if unknown:
        raise SizingError(f"unknown formula key(s) {sorted(unknown)}; expected keys {list(FORMULAS)}")
    if not (30.0 <= bolt_width <= 60.0):
        raise SizingError(f"bolt_width={bolt_width:g} cm is outside [30, 60] cm")
    H = float(height)
    d: dict = {}

    # 身丈 (背から). kimono-akinai kiso2-1-1, kimonolife: 身丈 = 身長;
    # kimonoculture: 身長 + 5.
    d["mitake"] = H + 5.0 if _pick(formulas, "mitake") == "height_plus_5" else H
    # 着丈, worn length. j-dress, petite: 0.83 H; so-bien: 0.80-0.83 H;
    # kimono-akinai: 長襦袢身丈 (H - 30) + 4.
    kf = _pick(formulas, "kitake")
    d["kitake"] = {"ratio_083": 0.83 * H, "ratio_080": 0.80 * H, "height_minus_26": H - 26.0}[kf]
    # おはしょり分 = 身丈 - 着丈 (kimono-akinai kiso2-1-1: 23-30 cm).
    d["ohashori"] = d["mitake"] - d["kitake"]
    if not 18.0 <= d["ohashori"] <= 36.0:
        raise SizingError(
            f"ohashori (mitake - kitake) = {d['ohashori']:.1f} cm is outside [18, 36] cm; "
            "check the mitake/kitake formulas"
        )
    # 裄: measured, else 0.4 H + 2 (kimono-akinai, kurowasai).
    yf = _pick(formulas, "yuki")
    d["yuki"] = float(yuki) if (yuki is not None and yf == "measured_or_04h_plus_2") else (0.4 * H + 2.0)
    # 袖幅 / 肩幅 split. kimonodaijiten: 袖幅 = 裄/2 + 2.5分; kotaro: 裄/2 + 5分;
    # so-bien: 裄/2 + 3分.
    split = _pick(formulas, "yuki_split")
    extra = {"kimonodaijiten": 2.5 * BU, "kotaro": 5 * BU, "so_bien": 3 * BU}[split]
    d["sodehaba"] = d["yuki"] / 2.0 + extra
    d["katahaba"] = d["yuki"] - d["sodehaba"]
    # 袖丈: 1尺3寸 standard (kimonoichiba, erishin); kurowasai H/3 - 2; kimono-akinai 0.3 H.
    sf = _pick(formulas, "sodetake")
    d["sodetake"] = {
        "standard": 13 * SUN,
        "third_height_minus_2": H / 3.0 - 2.0,
        "ratio_03": 0.3 * H,
    }[sf]
    # Standard values (kimono-akinai kiso3): 袖付 5寸5分, 袖口 6寸, 丸み 5分, 身八つ口 4寸.
    # 袖付 5寸–5寸3分 for adults around 140–149 cm (kimono-akinai kiso3).
    d["sodetsuke"] = 5.5 * SUN if H >= 150 else 5.2 * SUN
    d["sodeguchi"] = 6 * SUN
    d["sode_marumi"] = 5 * BU
    d["miyatsuguchi"] = 4 * SUN
    # 後幅 = hip/4 + 6 (kimonomodern ?p=15153; kotaro hip/4 + 2 + 4).
    d["ushirohaba"] = hip / 4.0 + 6.0
    # 前幅 = hip/4 + 1 (kimonomodern, kurowasai); kotaro: 後幅 - 1寸5分 (hip <= 100).
    if _pick(formulas, "maehaba") == "kotaro":
        d["maehaba"] = d["ushirohaba"] - (15 * BU if hip <= 100 else 10 * BU)
    else:
        d["maehaba"] = hip / 4.0 + 1.0
    # 衽幅 4寸, +1分 from hip 100, +2分 from 105, at most 4寸3分 (kotaro).
    ok = 4 * SUN + (1 * BU if hip >= 100 else 0.0) + (1 * BU if hip >= 105 else 0.0)
    d["okumihaba"] = min(ok, 4.3 * SUN)
    # 合褄幅 = 衽幅 - 3分, = 衽幅 for hip >= 100 (kotaro).
    d["aizumahaba"] = d["okumihaba"] - (0.0 if hip >= 100 else 3 * BU)
    # 抱幅: bust/4 + 2 (kotaro), clamped to 前幅 ± 3分; kurowasai bust/4 + 1;
    # sorakara11 前幅 - 4分.
    df = _pick(formulas, "dakihaba")
    daki = {
        "bust4_plus_2": bust / 4.0 + 2.0,
        "bust4_plus_1": bust / 4.0 + 1.0,
        "maehaba_minus_4bu": d["maehaba"] - 4 * BU,
    }[df]
    d["dakihaba"] = min(max(daki, d["maehaba"] - 3 * BU), d["maehaba"] + 3 * BU)
    # 褄下 = H/2 (kimono-akinai, kimonoichiba), at most about 83 (kimonoclub).
    tf = _pick(formulas, "tsumashita")
    d["tsumashita"] = min(
        {"half_height": H / 2.0, "half_height_plus_3": H / 2.0 + 3.0, "half_height_minus_2": H / 2.0 - 2.0}[
            tf
        ],
        83.0,
    )
    # 衽下がり 6寸 from 肩山, 5寸5分 below 150 cm tall (kotaro).
    d["okumisagari"] = 6 * SUN if H >= 150 else 5.5 * SUN
    # 衿肩あき = neck/4 + 0.5 (kotaro), standard 2寸3分.
    d["erikata_aki"] = neck / 4.0 + 0.5 if neck is not None else 2.3 * SUN
    # 繰越 7分, 8分 for bust >= 90 (kimonoichiba).
    d["kurikoshi"] = 8 * BU if bust >= 90 else 7 * BU
    # 衿幅 (広衿, worn folded in half) 3寸 (kimono-akinai kiso3).
    d["erihaba"] = 3 * SUN
    # 共衿丈, back centre to the 共衿 end, 47-50 cm (kurowasai); the short end.
    d["tomoeri_take"] = 47.0

    d["wide_bolt"] = bolt_width > WIDE_BOLT_THRESHOLD
    d["bolt_width"] = float(bolt_width)
    _apply_bolt_limits(d, hip)
    return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in d.items()}


def _apply_bolt_limits(d: dict, hip: float) -> None:
    W = d["bolt_width"]
    ease = 2 * d["ushirohaba"] + d["maehaba"] + d["okumihaba"] - hip
    if ease < MIN_WRAP_EASE:
        if not d["wide_bolt"]:
            raise SizingError(
                f"hip={hip:g} cm needs a wrap girth of {hip + MIN_WRAP_EASE:.1f} cm but the "
                f"standard panels give {hip + ease:.1f} cm (ease {ease:.1f} < "
                f"{MIN_WRAP_EASE:g} cm): the hip limit of a {W:g} cm bolt is about "
                f"{_max_hip():.1f} cm; use a wide bolt (bolt_width > {WIDE_BOLT_THRESHOLD:g})"
            )
        deficit = MIN_WRAP_EASE - ease
        d["ushirohaba"] += deficit / 3.0
        d["maehaba"] += deficit / 3.0
        ease = MIN_WRAP_EASE
    d["wrap_ease"] = ease
    sa_waki = W - SA_SENUI - d["ushirohaba"]
    if sa_waki < SA_WAKI_MIN:
        raise SizingError(
            f"ushirohaba={d['ushirohaba']:.2f} cm leaves a side-seam allowance of "
            f"{sa_waki:.2f} cm on a {W:g} cm bolt; at least {SA_WAKI_MIN:.2f} cm is needed"
        )
    max_sode = W - SA_SODETSUKE - SA_SODEGUCHI
    max_kata = W - SA_SENUI - SA_WAKI_MIN
    if d["sodehaba"] > max_sode:
        # a sleeve at the bolt limit gives the rest of 裄 to the shoulder
        # (kimonoclub post_140: both top out at about 34 cm)
        d["sodehaba"] = max_sode
        d["katahaba"] = d["yuki"] - max_sode
    if d["katahaba"] > max_kata:
        raise SizingError(
            f"yuki={d['yuki']:.1f} cm (sodehaba {d['sodehaba']:.2f}, katahaba "
            f"{d['katahaba']:.2f}) exceeds the bolt limit yuki <= "
            f"{max_sode + max_kata:.1f} cm of a {W:g} cm bolt"
        )


def _max_hip() -> float:
    # ease(hip) = 0.75 hip + 28.15 (4寸 衽) - hip = 28.15 - 0.25 hip >= MIN_WRAP_EASE
    return (2 * 6.0 + 1.0 + 4 * SUN - MIN_WRAP_EASE) / 0.25


def sizing_options(config_sizing: dict) -> dict:
    """The keyword options of :func:`tailoring_dimensions` from config.yaml's ``sizing:`` mapping.

    Parameters
    ----------
    config_sizing : dict
        config.yaml's ``sizing:`` mapping: ``bolt_width`` (cm) and, optionally,
        ``formulas``.

    Returns
    -------
    dict
        ``{"bolt_width": cm, "formulas": {dimension: formula name}}``.
    """
    return {"bolt_width": config_sizing["bolt_width"], "formulas": dict(config_sizing.get("formulas") or {})}


def body_dimensions(body: dict, *, bolt_width: float = BOLT_WIDTH, formulas: dict | None = None) -> dict:
    """:func:`tailoring_dimensions` of a body mapping.

    Parameters
    ----------
    body : mapping
        A config body, a manifest row or meta.yaml's ``body_cm``: the
        measurements (cm); other keys such as ``name``, and measurements given
        as None, are left out (:meth:`Body.from_mapping`).
    bolt_width : float
        Usable bolt width, cm.
    formulas : dict, optional
        Alternative formula per dimension, see :data:`FORMULAS`.

    Returns
    -------
    dict
        As :func:`tailoring_dimensions`: ``{name: cm}`` and the bolt figures.

    Raises
    ------
    SizingError
        As :func:`tailoring_dimensions`.
    """
    return tailoring_dimensions(**Body.from_mapping(body).as_dict(), formulas=formulas, bolt_width=bolt_width)


def run(body: dict, out_json, *, bolt_width: float = BOLT_WIDTH, formulas: dict | None = None):
    """Stage ``size_body``: a config body -> its tailoring dimensions JSON (cm).

    Parameters
    ----------
    body : dict
        A body of config.yaml: ``name`` and the measurements (cm).
    out_json : str or path-like
        Written with ``name``, ``unit`` (``"cm"``), ``body`` (the measurements
        given) and every entry of the returned dict.
    bolt_width : float
        Usable bolt width, cm.
    formulas : dict, optional
        Alternative formula per dimension, see :data:`FORMULAS`.

    Returns
    -------
    dict
        As :func:`tailoring_dimensions`.

    Raises
    ------
    SizingError
        As :func:`tailoring_dimensions`, the message prefixed with the body's name.
    """

    measures = {k: body[k] for k in MEASUREMENTS if body.get(k) is not None}
    try:
        dims = tailoring_dimensions(**measures, formulas=formulas, bolt_width=bolt_width)
    except SizingError as exc:
        raise SizingError(f"body {body.get('name', '?')!r}: {exc}") from None
    write_json(out_json, {"name": body.get("name"), "unit": "cm", "body": measures, **dims})
    return dims
