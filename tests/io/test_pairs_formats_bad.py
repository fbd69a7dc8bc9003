"""A FileStorage-looking pose-pair file that is not a map gives a one-line InputError, not cv2.error."""

from __future__ import annotations

import pytest

from handeye_cli.errors import InputError
from handeye_cli.io.pairs_formats import read_opencv_pairs


@pytest.mark.parametrize("data", [b"%YAML:1.", b"%YAML:1.0\n---\n- 1\n- 2\n"])
def test_a_filestorage_file_without_a_top_level_map_is_an_input_error(data):
    with pytest.raises(InputError, match="pairs.yml: an OpenCV FileStorage file without a top-level map"):
        read_opencv_pairs(data, "pairs.yml")
