"""Every file of examples/ is what it says: a design file loads as a valid design, and a
study config (with [variables], [objective], [optimizer], [robust] or [face_width]) loads
with the design its header's command names (the seed without one): bounds valid, every
start strictly inside them; a config of ``swgjax load`` gives its settings."""

import argparse
import re
from pathlib import Path

import pytest

import swgjax
from optim import load_config
from swgjax._cli._load import settings_from_args

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
STUDY_TABLES = {"variables", "objective", "optimizer", "robust", "face_width"}


def test_there_are_examples():
    assert len(EXAMPLES) >= 10


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_loads(path):
    values = swgjax.read_toml(path)
    tables = {k for k, v in values.items() if isinstance(v, dict)}
    if not tables:
        swgjax.load_design(path)
        return
    if tables & STUDY_TABLES and "sweep" not in tables:
        design = re.search(r"--design (examples/\S+\.toml)", path.read_text())
        load_config(path, swgjax.load_design(ROOT / design.group(1)) if design else None)
    elif tables <= {"contact", "rating", "face_width"}:  # a config of swgjax load
        contact, rating = settings_from_args(argparse.Namespace(config=str(path), resolution=None, rated_torque=None, face_width=None))
        assert isinstance(contact, swgjax.Contact) and isinstance(rating, swgjax.Rating)
