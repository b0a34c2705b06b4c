from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "raw_scans"

#: Seven bodies from petite (148 cm) to tall (168 cm): the generator's test set.
SEVEN_BODIES = [
    {"height": 148, "bust": 80, "waist": 61, "hip": 87, "yuki": 61},
    {"height": 153, "bust": 80, "waist": 61, "hip": 89, "yuki": 63},
    {"height": 155, "bust": 78, "waist": 60, "hip": 86, "yuki": 64},
    {"height": 158, "bust": 83, "waist": 64, "hip": 91, "yuki": 65},
    {"height": 160, "bust": 86, "waist": 67, "hip": 93, "yuki": 66},
    {"height": 166, "bust": 80, "waist": 62, "hip": 88, "yuki": 68},
    {"height": 168, "bust": 85, "waist": 66, "hip": 93, "yuki": 69},
]


@pytest.fixture(scope="session")
def template_spec():
    from kimono_pipeline.synth import template_spec as ts

    return ts()


@pytest.fixture(scope="session")
def seven_kimono(template_spec):
    from kimono_pipeline.synth import kimono_for

    return [kimono_for(b, template_spec) for b in SEVEN_BODIES]
