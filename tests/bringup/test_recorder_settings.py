"""The recorder's parameters and writer refuse bad input with a one-line reason."""
import pytest

pytest.importorskip("rclpy")

from nanopos_bringup.bag import BagWriter  # noqa: E402
from nanopos_bringup.recorder_node import _validate  # noqa: E402


@pytest.mark.parametrize("values, key", [
    ({"output_dir": "", "topics": [], "types": []}, "output_dir"),
    ({"output_dir": "/tmp/x", "topics": ["/a"], "types": []}, "types"),
    ({"output_dir": "/tmp/x", "topics": ["/a"], "types": ["not_a_type"]}, "not_a_type"),
    ({"output_dir": "/tmp/x", "topics": ["/a"], "types": ["no_pkg/msg/Nope"]}, "no_pkg"),
])
def test_bad_recorder_parameters(values, key):
    with pytest.raises(ValueError) as err:
        _validate(values)
    assert key in str(err.value) and "\n" not in str(err.value)


def test_writer_will_not_overwrite_a_recording(tmp_path):
    (tmp_path / "old.mcap").write_bytes(b"x")
    with pytest.raises(ValueError, match="not empty"):
        BagWriter(tmp_path)
