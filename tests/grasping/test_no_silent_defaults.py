"""No silent defaults: a problem file names its fingertip, a Contact with a fingertip its model."""

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.errors import ProblemFileError, ValidationError
from grasp.grasping.problem import Contact, contact_frame
from grasp.grasping.problem_file import REQUIRED_FINGERTIP_KEYS, read_problem_file

TIP_KEYS = {
    "shape": '"hemisphere"',
    "radius": "0.0076",
    "material": '"RTV 23"',
    "friction": "1.0",
    "model": '"power_law"',
}
REST = """
[object]
shape = "box"
size = [0.05, 0.05, 0.05]
mass = 0.2

[[contacts]]
point = [0.025, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
{c0}
[[contacts]]
point = [-0.025, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
{c1}
"""


def _file(tmp_path, fingertip: dict, c0: str = "", c1: str = "") -> str:
    head = "[fingertip]\n" + "".join(f"{k} = {v}\n" for k, v in fingertip.items())
    path = tmp_path / "p.toml"
    path.write_text((head if fingertip else "") + REST.format(c0=c0, c1=c1), encoding="utf-8")
    return path


def test_complete_fingertip_reads(tmp_path):
    assert set(REQUIRED_FINGERTIP_KEYS) == set(TIP_KEYS)
    spec = read_problem_file(_file(tmp_path, TIP_KEYS))
    assert spec.fingertip.material == "RTV 23"
    assert spec.fingertip.model == "power_law"


@pytest.mark.parametrize("key", REQUIRED_FINGERTIP_KEYS)
def test_each_missing_fingertip_key_is_named(tmp_path, key):
    keys = {k: v for k, v in TIP_KEYS.items() if k != key}
    path = _file(tmp_path, keys)
    with pytest.raises(ProblemFileError) as info:
        read_problem_file(path)
    assert info.value.key == f"fingertip.{key}"
    assert f"missing key {key!r}" in str(info.value)
    assert str(path) in str(info.value)


def test_no_fingertip_table_is_refused(tmp_path):
    with pytest.raises(ProblemFileError, match="no default") as info:
        read_problem_file(_file(tmp_path, {}))
    assert info.value.key == "fingertip.shape"


def test_keys_on_every_contact_count(tmp_path):
    keys = {k: v for k, v in TIP_KEYS.items() if k != "friction"}
    spec = read_problem_file(_file(tmp_path, keys, "friction = 0.7", "friction = 0.9"))
    assert [c.fingertip.friction for c in spec.contacts] == [0.7, 0.9]
    with pytest.raises(ProblemFileError, match=r"contacts\[1\]") as info:
        read_problem_file(_file(tmp_path, keys, "friction = 0.7"))
    assert info.value.key == "fingertip.friction"


def test_contact_with_fingertip_needs_its_model():
    tip = Hemisphere(0.0076, "RTV 23")
    frame = contact_frame([-1.0, 0.0, 0.0])
    with pytest.raises(ValidationError, match="model") as info:
        Contact("thumb", [0.02, 0, 0], frame, fingertip=tip)
    assert info.value.name == "contacts['thumb'].model"
    point = Contact("thumb", [0.02, 0, 0], frame)  # no fingertip: a point contact
    assert point.model == "point"
    soft = Contact("thumb", [0.02, 0, 0], frame, model="power_law", fingertip=tip)
    assert soft.model == "power_law"
    assert soft.wrench_model.convex is False
    assert np.allclose(soft.frame_world, frame)
