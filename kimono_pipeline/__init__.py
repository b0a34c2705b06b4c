"""kimono_pipeline: CG kimono that fit a wearer's body, from scans of tailored kimono.

Units: centimetres for every tailoring dimension, 3D coordinate and bolt (UV)
coordinate inside the package; raw scans are millimetres and are converted at
the edges (see :mod:`kimono_pipeline.io`).
"""

__version__ = "0.1.0"
