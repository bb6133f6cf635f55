"""The CPU engine's outputs are bitwise those recorded (tests/engine_golden.py).

A change of the kernels that is meant to leave the paper's model as it is (a refactoring, a
new helper shared with the CUDA engine) must keep every array of every case bit for bit.
The recording depends on the CPU model and the Numba version (the pair loop lets LLVM
contract and vectorise), so on another platform the test is skipped; re-record there with
``python tests/engine_golden.py`` from a commit known to be right.
"""

from __future__ import annotations

import numpy as np
import pytest
from engine_golden import CASES, GOLDEN, platform, run_case


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(GOLDEN) as data:
        recorded = {k: data[k] for k in data.files}
    if str(recorded["platform"]) != platform():
        pytest.skip(f"recorded on {recorded['platform']}, this is {platform()}")
    return recorded


@pytest.mark.parametrize("case", CASES)
def test_engine_bitwise_as_recorded(golden: dict[str, np.ndarray], case: str) -> None:
    out = run_case(case)
    assert out["step"] == golden[f"{case}/step"] == 2500
    for key, value in out.items():
        ref = golden[f"{case}/{key}"]
        assert value.dtype == ref.dtype and value.shape == ref.shape, key
        assert np.array_equal(value, ref), f"{case}: {key} differs from the recording"
