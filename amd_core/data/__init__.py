"""Datasets in the HumanML3D format: building them from real motion capture, and loading them.

`amd_core.data.build` turns a motion-capture source (Bandai-Namco BVH, DeepMimic JSON) into a
HumanML3D-format folder; `amd_core.data.loader` reads any such folder, the real HumanML3D
dataset included, as torch datasets of single segments and of consecutive segment pairs.
"""
