"""AIST++-style music/dance folders: pairing by music id, resampling, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import soundfile

from amd_core.audio.aist import find_music_dance_pairs, load_pair_joints, music_id_for
from amd_core.errors import FileFormatError


def _write_music(path):
    t = np.arange(22050) / 22050
    soundfile.write(path, (0.3 * np.sin(2 * np.pi * 440 * t)).astype(np.float32), 22050)


def test_motions_pair_with_music_by_aist_music_id(tmp_path, reference_clip):
    (tmp_path / "motions").mkdir()
    (tmp_path / "music").mkdir()
    name = "gBR_sBM_cAll_d04_mBR0_ch01"
    # 60 fps joints, as AIST++ keypoints are: every third frame is a 20 fps frame.
    joints = np.repeat(reference_clip["joints"], 3, axis=0)[: 3 * 60]
    np.save(tmp_path / "motions" / f"{name}.npy", joints)
    _write_music(tmp_path / "music" / "mBR0.wav")
    pairs = find_music_dance_pairs(tmp_path)
    assert [(p.name, p.music_path.name) for p in pairs] == [(name, "mBR0.wav")]
    resampled = load_pair_joints(pairs[0], source_fps=60)
    assert resampled.shape == (60, 22, 3)
    assert music_id_for("solo_take") == "solo_take"


def test_missing_music_and_bad_layout_say_what_is_wrong(tmp_path):
    with pytest.raises(FileFormatError, match="motions/"):
        find_music_dance_pairs(tmp_path)
    (tmp_path / "motions").mkdir()
    (tmp_path / "music").mkdir()
    np.save(tmp_path / "motions" / "gJB_sFM_cAll_d09_mJB5_ch05.npy", np.zeros((10, 22, 3)))
    with pytest.raises(FileFormatError, match="mJB5.wav"):
        find_music_dance_pairs(tmp_path)
    _write_music(tmp_path / "music" / "mJB5.wav")
    np.save(tmp_path / "motions" / "gJB_sFM_cAll_d09_mJB5_ch05.npy", np.zeros((10, 24, 3)))
    with pytest.raises(FileFormatError, match=r"\(frames, 22, 3\)"):
        load_pair_joints(find_music_dance_pairs(tmp_path)[0], source_fps=60)
