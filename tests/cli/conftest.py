"""The command-line tests' map file (tests/cli/test_cli.py, tests/cli/test_gamma_per.py)."""

import numpy as np
import pytest

from tests.map_files import diagonal_hill


@pytest.fixture
def terrain_csv(tmp_path):
    # file layout "lower": rows along x2, so write the transpose of the (x1, x2) grid
    path = tmp_path / "terrain.csv"
    np.savetxt(path, diagonal_hill().T, delimiter=",")
    return path
