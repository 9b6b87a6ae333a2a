"""grasplab_core.cameras.load_intrinsics: the one reader of intrinsics (presets, .json, bare matrices)."""

import json

import numpy as np
import pytest
from grasplab_core.cameras import CAMERAS, Intrinsics, load_intrinsics
from grasplab_core.errors import InputError


def test_a_preset_a_json_and_a_bare_matrix_give_the_same_camera(tmp_path):
    rs = CAMERAS["realsense"]
    assert load_intrinsics("realsense") is rs and (rs.width, rs.height) == (640, 480)
    (tmp_path / "cam.json").write_text(json.dumps({"width": 640, "height": 480, "fx": rs.fx, "fy": rs.fy,
                                                    "cx": rs.cx, "cy": rs.cy}))
    np.savetxt(tmp_path / "K.txt", rs.matrix)
    np.save(tmp_path / "K.npy", rs.matrix)
    assert load_intrinsics(tmp_path / "cam.json") == rs
    assert load_intrinsics(tmp_path / "K.txt", "--K", (640, 480)) == rs
    assert load_intrinsics(tmp_path / "K.npy", "--K", (640, 480)) == rs
    np.testing.assert_array_equal(rs.matrix, [[rs.fx, 0, rs.cx], [0, rs.fy, rs.cy], [0, 0, 1]])
    assert Intrinsics.from_dict(json.loads(json.dumps(rs.to_dict()))) == rs


def test_bad_intrinsics_are_one_line_naming_the_option(tmp_path):
    with pytest.raises(InputError, match=r"--camera realsens: not a preset .*; did you mean 'realsense'\?"):
        load_intrinsics("realsens")
    np.savetxt(tmp_path / "K.txt", np.eye(3))
    with pytest.raises(InputError, match=r"--camera .*K\.txt: a bare matrix has no image size"):
        load_intrinsics(tmp_path / "K.txt")
    (tmp_path / "bad.txt").write_text("1 2 3")
    with pytest.raises(InputError, match=r"--K .*bad\.txt: expected a 3x3 pinhole matrix"):
        load_intrinsics(tmp_path / "bad.txt", "--K", (16, 16))
    (tmp_path / "half.json").write_text(json.dumps({"fx": 5.0}))
    with pytest.raises(InputError, match=r"--camera .*half\.json: cannot read intrinsics \(KeyError") as e:
        load_intrinsics(tmp_path / "half.json")
    assert "\n" not in str(e.value)
