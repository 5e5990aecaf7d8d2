"""ASF/AMC parsing: real CMU files load; malformed AMC files raise MotionFileError (file, line)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CMU

from topoik_robot.errors import MotionFileError
from topoik_robot.motions import read_amc, read_asf, retarget_amc

ASF = """# tiny skeleton
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lfemur
     direction 0 -1 0
     length 7.0
     axis 0 0 20 XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name ltibia
     direction 0 -1 0
     length 7.0
     axis 0 0 20 XYZ
    dof rx
    limits (-10.0 170.0)
  end
:hierarchy
  begin
    root lfemur
    lfemur ltibia
  end
"""

AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 1 17 2 0 0 0
lfemur 10 0 0
ltibia 20
2
root 1 17 2 0 0 0
lfemur 11 0 0
ltibia 21
"""


@pytest.fixture()
def tiny(tmp_path: Path) -> Path:
    (tmp_path / "tiny.asf").write_text(ASF)
    return tmp_path / "tiny.asf"


def _amc(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "clip.amc"
    p.write_text(text)
    return p


def test_tiny_roundtrip(tiny: Path, tmp_path: Path) -> None:
    sk = read_asf(tiny)
    mo = read_amc(_amc(tmp_path, AMC), sk)
    assert mo.n_frames == 2
    np.testing.assert_allclose(mo.values["lfemur"][:, 0], [10, 11])
    np.testing.assert_allclose(mo.values["ltibia"][:, 0], [20, 21])


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (AMC.replace("ltibia 21\n", ""), 7, "lacks ltibia"),  # truncated last frame
        (AMC.replace("lfemur 11 0 0", "lfemur 11 0"), 9, "needs 3 values"),  # value count
        (AMC.replace("ltibia 20", "lknee 20"), 6, "unknown bone"),
        (AMC.replace("lfemur 10 0 0", "lfemur 1O 0 0"), 5, "bad number"),
        (AMC.replace("lfemur 10 0 0", "lfemur nan 0 0"), 5, "non-finite"),
        (AMC.replace("\n2\n", "\n3\n"), 7, "follows frame"),
    ],
)
def test_malformed_amc(tiny: Path, tmp_path: Path, text: str, line: int, words: str) -> None:
    sk = read_asf(tiny)
    path = _amc(tmp_path, text)
    with pytest.raises(MotionFileError) as info:
        read_amc(path, sk)
    assert info.value.path == path
    assert info.value.line == line
    assert words in str(info.value)
    assert str(path) in str(info.value)


def test_retarget_refuses_incomplete_skeleton(tiny: Path, tmp_path: Path, character) -> None:
    """A skeleton lacking the humanoid's bones is an error, not a half-filled pose."""
    with pytest.raises(MotionFileError, match="lacks bone"):
        retarget_amc(tiny, _amc(tmp_path, AMC), character)


def test_real_asf_amc_parse() -> None:
    if not (CMU / "asfamc").is_dir():
        pytest.skip("CMU mocap not found at ../shared/data/cmu")
    sk = read_asf(CMU / "asfamc" / "13" / "13.asf")
    assert len(sk.bones) == 30
    assert abs(sk.length_unit - 0.056444) < 1e-5
    mo = read_amc(CMU / "asfamc" / "13" / "13_34.amc", sk)
    assert mo.n_frames == 1417
    assert mo.values["root"].shape == (1417, 6)
