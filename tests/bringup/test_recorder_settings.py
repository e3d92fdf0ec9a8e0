"""The recorder's parameters and writer refuse bad input with a one-line reason."""
import pytest

pytest.importorskip("rclpy")

from nanopos_bringup.bag import BagWriter  # noqa: E402
from nanopos_bringup.cli import main  # noqa: E402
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


def test_launch_refuses_a_run_folder_that_holds_a_recording(tmp_path, capsys):
    """Before anything starts: a run into such a folder used to end with the old recording's
    summary, since its recorder refused to start."""
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "bag.mcap").write_bytes(b"x")
    assert main(["launch", "default", "--record", str(tmp_path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("error: run folder") and str(tmp_path / "bag") in error
    assert "\n" not in error and not (tmp_path / "logs").exists()
