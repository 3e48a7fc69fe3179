"""The scene contract: docs generated from the schema, nested tables validated with a
one-line message naming file, table and key, and a scene dict building like its file."""

from pathlib import Path

import numpy as np
import pytest

from hairsim.errors import SceneError
from hairsim.output import toml_bytes
from hairsim.scene import build
from hairsim.scene.schema import markdown

ROOT = Path(__file__).resolve().parents[2]


def _scene(**obj):
    return {"simulation": {"frames": 2, "dt": 1e-3},
            "object": [{"kind": "hair", "generate": {"type": "straight_strands", "roots": [[0, 0, 0]],
                                                     "segments": 4}, **obj}]}


def test_scene_docs_are_generated_from_the_schema():
    assert (ROOT / "docs" / "scenes.md").read_text() == markdown()


@pytest.mark.parametrize("obj, message", [
    ({"transform": {"translate": [0, 0]}}, "transform: key 'translate' must be a list of 3 finite numbers"),
    ({"transform": {"spin": 3}}, "transform: unknown key 'spin'"),
    ({"motion": {"angles": [0.0]}}, "motion: missing required key 'times'"),
    ({"motion": {"times": [0.0, 0.0]}}, "motion: key 'times' must be a non-empty list of strictly increasing"),
    ({"nail": {"box": [[0, 0, 0]]}}, "nail: key 'box' must be [[x0, y0, z0], [x1, y1, z1]]"),
    ({"generate": {"type": "straight_strands", "roots": [[0, 0, 0]], "segments": 0}}, "key 'segments' must be > 0"),
    ({"generate": {"type": "spiral"}}, "key 'type' must be one of"),
    ({"velocity": [0, float("nan"), 0]}, "key 'velocity' must be a list of 3 finite numbers"),
])
def test_nested_tables_are_checked_with_one_line_naming_the_key(obj, message):
    with pytest.raises(SceneError) as err:
        build(_scene(**obj))
    text = str(err.value)
    assert message in text and "[[object]] #1" in text and "\n" not in text


def test_event_actions_need_their_keys():
    data = _scene()
    data["event"] = [{"time": 0.1, "action": "drag"}]
    with pytest.raises(SceneError, match=r"\[\[event\]\] #1: action 'drag' needs key 'particle'"):
        build(data)


def test_a_scene_dict_builds_the_same_system_as_its_file(tmp_path):
    data = _scene(velocity=[0.1, 0.0, 0.0])
    path = tmp_path / "s.toml"
    path.write_bytes(toml_bytes(data))
    a, b = build(data), build(path)
    assert a.sha256 == b.sha256
    for s in (a, b):
        s.system.advance(0.01, 1e-3, "symplectic_euler")
    assert np.array_equal(a.system.state.x, b.system.state.x)


@pytest.mark.parametrize("obj, field, replacement", [
    ({"bend": 2.0}, None, "bending_stiffness"),
    ({"stretch": 50.0}, None, "stretch_stiffness"),
    ({"torsion": 1.0}, None, "twist_stiffness"),
    ({"altitude": 1.0}, None, "bending_stiffness"),
    ({"straight_angle": 4.0}, None, "frame"),
    ({}, {"kind": "wind", "coupling": 0.01}, "air_drag"),
])
def test_retired_keys_name_their_replacement_in_one_line(obj, field, replacement):
    scene = _scene(**obj)
    if field is not None:
        scene["field"] = [field]
    with pytest.raises(SceneError) as err:
        build(scene)
    text = str(err.value)
    assert "retired" in text and replacement in text and "\n" not in text


def test_a_retired_key_in_an_override_names_its_replacement():
    from hairsim.scene.overrides import check_path

    with pytest.raises(SceneError, match="retired: give bending_stiffness"):
        check_path("object.hair.bend")


@pytest.mark.parametrize("kind, name, other", [("hair", "human_hair", "cotton"), ("cloth", "cotton", "jelly"),
                                               ("volume", "jelly", "human_hair")])
def test_presets_fit_their_kind_and_explicit_keys_override_them(kind, name, other):
    from hairsim.scene.objects import _material

    spec = {k: None for k in ("stretch_stiffness", "bending_stiffness", "twist_stiffness", "shear_stiffness",
                              "youngs_modulus", "shear_modulus", "radius", "poisson", "damping", "air_drag",
                              "density")}
    values, density = _material("here", {**spec, "kind": kind, "material": name, "damping": 0.5})
    assert values["damping"] == 0.5 and density is not None
    with pytest.raises(SceneError, match=f"material '{other}' is not for {kind} objects"):
        _material("here", {**spec, "kind": kind, "material": other})


@pytest.mark.parametrize("nu", [0.2, 0.5])
def test_a_volume_poisson_ratio_outside_what_the_network_can_be_is_one_line(nu):
    scene = {"simulation": {"frames": 2, "dt": 1e-3},
             "object": [{"kind": "volume", "poisson": nu, "generate": {"type": "tet_box", "k": 1}}]}
    with pytest.raises(SceneError) as err:
        build(scene)
    text = str(err.value)
    assert "\n" not in text and "key 'poisson'" in text and "at least 0.25" in text and "below 0.5" in text, text
