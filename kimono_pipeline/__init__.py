"""kimono_pipeline: CG kimono that fit a wearer's body, from scans of tailored kimono.

The layers, bottom up (``docs/architecture.md``): :mod:`~kimono_pipeline.errors`,
:mod:`~kimono_pipeline.tailoring` (sizing, bolt), :mod:`~kimono_pipeline.mesh`
(files, topology, measuring), :mod:`~kimono_pipeline.config` (the input sheets),
:mod:`~kimono_pipeline.scan` (clean, register), :mod:`~kimono_pipeline.correspond`,
:mod:`~kimono_pipeline.library`, :mod:`~kimono_pipeline.fit`,
:mod:`~kimono_pipeline.texture`, :mod:`~kimono_pipeline.report`, and on top
:mod:`~kimono_pipeline.serve` and :mod:`~kimono_pipeline.cli`.
:mod:`~kimono_pipeline.synthetic` (the virtual tailor and scanner) makes the
shipped data and is used by no stage.

Units: centimetres for every tailoring dimension, 3D coordinate and bolt (UV)
coordinate inside the package. A raw scan, and the clean stage's copy of it, are
in the unit the scan's ``meta.yaml`` names (the shipped scans: millimetres); the
registration converts to cm (:mod:`kimono_pipeline.scan.register`), and every
later PLY, OBJ and npz file is in cm. glTF files are in metres
(:mod:`kimono_pipeline.mesh.gltf`).
"""

__version__ = "0.1.0"

#: the public API, each name from the module that defines it; imported on first use
#: (PEP 562), so ``import kimono_pipeline.tailoring.sizing`` loads no solver
_API = {
    "Body": "tailoring.sizing",
    "ClothRelaxer": "texture.cloth",
    "Corresponder": "correspond.solver",
    "CorrespondSettings": "correspond.settings",
    "Fitter": "fit",
    "FitSettings": "fit",
    "InputError": "errors",
    "UVCorrector": "texture.uv",
    "build_library": "library.build",
    "clean": "scan.clean",
    "cutting_layout": "tailoring.bolt",
    "fit_body": "fit",
    "load_library": "io",
    "register": "scan.register",
    "tailoring_dimensions": "tailoring.sizing",
}


def __getattr__(name):
    if name in _API:
        import importlib  # noqa: PLC0415

        return getattr(importlib.import_module(f"{__name__}.{_API[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))


__all__ = [
    "Body",
    "ClothRelaxer",
    "Corresponder",
    "CorrespondSettings",
    "Fitter",
    "FitSettings",
    "InputError",
    "UVCorrector",
    "__version__",
    "build_library",
    "clean",
    "cutting_layout",
    "fit_body",
    "load_library",
    "register",
    "tailoring_dimensions",
]
