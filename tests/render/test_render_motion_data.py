"""What the viewport derives from a motion before any GL: interpolation between 20 fps frames,
segment lookups, foot contacts, the path ribbon, and clear errors for bad arrays."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_studio.render.display_motion import DisplayMotion
from amd_studio.render.foot_contacts import detect_foot_contacts
from amd_studio.render.geometry import floor_disc, open_cylinder, path_ribbon, uv_sphere


def random_motion(frames: int = 5, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(frames, 22, 3)).astype(np.float32)


def test_positions_are_interpolated_between_frames_and_clamped_at_the_ends():
    joints = random_motion()
    motion = DisplayMotion.build(joints)
    np.testing.assert_allclose(motion.pose_at(2.25), 0.75 * joints[2] + 0.25 * joints[3], atol=1e-6)
    np.testing.assert_array_equal(motion.pose_at(3.0), joints[3])
    np.testing.assert_array_equal(motion.pose_at(-4.0), joints[0])
    np.testing.assert_array_equal(motion.pose_at(99.0), joints[-1])


def test_segment_colour_and_contacts_come_from_the_nearest_frame():
    joints = random_motion(4)
    palette = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    contacts = np.zeros((4, 4), bool)
    contacts[2, 1] = True
    motion = DisplayMotion.build(joints, np.array([0, 0, 1, 1]), palette, contacts)
    np.testing.assert_array_equal(motion.segment_colour_at(1.4), palette[0])
    np.testing.assert_array_equal(motion.segment_colour_at(1.5), palette[1])
    assert motion.contacts_at(2.3)[1] and not motion.contacts_at(0.9).any()


def test_reference_clip_contacts_follow_humanml3d_where_the_feet_are_low(reference_clip):
    """Away from lifted feet the viewport's contacts are exactly the contact channels of
    HumanML3D's own features for the clip (last 4 numbers of each row). The clip's joints
    were decoded from its features, row for row, so feature row i compares joint frames i
    and i+1 and the last row has no next frame here."""
    joints = reference_clip["joints"]
    contacts = detect_foot_contacts(joints)
    channels = reference_clip["features"][:-1, -4:] > 0.5
    assert contacts.shape == (len(joints), 4)
    np.testing.assert_array_equal(contacts[-1], contacts[-2])
    low = joints[:-1][:, [7, 10, 8, 11], 1] < np.array([0.12, 0.06, 0.12, 0.06])
    np.testing.assert_array_equal(contacts[:-1][low], channels[low])
    assert not contacts[:-1][~low].any()
    assert contacts.any() and not contacts.all()


def test_a_foot_held_still_in_the_air_is_not_a_contact():
    joints = np.zeros((3, 22, 3), np.float32)
    joints[:, 7, 1] = 0.5  # left ankle held half a metre up, not moving
    contacts = detect_foot_contacts(joints)
    assert not contacts[:, 0].any()
    assert contacts[:, 1:].all()  # the other foot joints rest on the floor


def test_moving_feet_are_not_contacts():
    joints = np.zeros((3, 22, 3), np.float32)
    joints[:, 10, 2] = [0.0, 0.1, 0.2]  # the left toe slides 10 cm per frame
    assert not detect_foot_contacts(joints)[:, 1].any()


def test_bad_motion_arrays_are_refused_with_the_reason():
    joints = random_motion(4)
    with pytest.raises(InvalidInputError, match=r"\(frames, 22, 3\)"):
        DisplayMotion.build(joints[:, :21])
    broken = joints.copy()
    broken[2, 5, 1] = np.nan
    with pytest.raises(InvalidInputError, match="frame 2"):
        DisplayMotion.build(broken)
    with pytest.raises(InvalidInputError, match="palette has 1 colours"):
        DisplayMotion.build(joints, np.array([0, 0, 1, 1]), np.array([[0.5, 0.5, 0.5]]))
    with pytest.raises(InvalidInputError, match="one per frame"):
        DisplayMotion.build(joints, np.array([0, 0, 0]))
    with pytest.raises(InvalidInputError, match="0..255"):
        DisplayMotion.build(joints, palette=np.array([[255.0, 0.0, 0.0]]))
    with pytest.raises(InvalidInputError, match="contacts must be"):
        DisplayMotion.build(joints, contacts=np.zeros((4, 4)))
    with pytest.raises(InvalidInputError, match="finite"):
        DisplayMotion.build(joints).pose_at(float("nan"))


def test_path_ribbon_has_constant_width_across_the_direction_of_travel():
    t = np.linspace(0.0, np.pi, 30)
    points = np.stack([np.cos(t), np.sin(t)], axis=1) * 2.0
    strip = path_ribbon(points, half_width=0.05)
    left, right = strip[0::2, :2], strip[1::2, :2]
    np.testing.assert_allclose(np.linalg.norm(left - right, axis=1), 0.1, atol=1e-5)
    np.testing.assert_allclose((left + right) / 2.0, points, atol=1e-5)
    np.testing.assert_array_equal(strip[0::2, 2], np.arange(30))


def test_path_ribbon_of_a_character_standing_still_has_no_spikes():
    points = np.array([[0.0, 0.0], [0.0, 0.0], [0.5, 0.0], [0.5, 0.0], [0.5, 0.0]])
    strip = path_ribbon(points, half_width=0.02)
    assert np.all(np.isfinite(strip))
    np.testing.assert_allclose(np.abs(strip[:, 1]), 0.02, atol=1e-6)  # offsets stay across x
    still = path_ribbon(np.zeros((3, 2)), half_width=0.02)
    assert np.all(np.isfinite(still))


def test_meshes_are_closed_where_they_should_be_and_face_outwards():
    sphere = uv_sphere(14, 8)
    positions, normals = sphere.vertices[:, :3], sphere.vertices[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(positions, axis=1), 1.0, atol=1e-6)
    for mesh in (sphere, open_cylinder(12)):
        triangles = mesh.vertices[mesh.indices.reshape(-1, 3), :3]
        face_normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        centres = triangles.mean(axis=1) * np.array([1.0, 0.0 if mesh is not sphere else 1.0, 1.0])
        big = np.linalg.norm(face_normals, axis=1) > 1e-9  # pole triangles collapse to lines
        assert np.all(np.einsum("ij,ij->i", face_normals[big], centres[big]) > 0.0)
    assert sphere.triangle_count == 14 * 8 * 2
    offsets, indices = floor_disc(np.array([0.0, 1.0, 3.0]), segments=16)
    assert indices.max() < len(offsets)
    assert np.max(np.linalg.norm(offsets, axis=1)) == pytest.approx(3.0)
