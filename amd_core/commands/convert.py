"""`amd convert IN OUT`: HumanML3D .npy motions <-> BVH files.

    amd convert results/sample00.npy take.bvh --fps 30
    amd convert take.bvh take_joints.npy
    amd convert clip.bvh clip_features.npy --to features
    amd convert take.bvh take_mixamo.bvh --rig mixamo
    amd convert cmu_walk.bvh walk.glb --rig unreal
"""

from __future__ import annotations

import argparse
from pathlib import Path

from amd_core.bvh.writer import EULER_ORDERS
from amd_core.skeleton_profiles.profiles import RIGS

DESCRIPTION = """\
Convert between HumanML3D-format .npy motions and BVH files.

.npy inputs hold joints (frames, 22, 3) in metres, Y up, 20 fps, or 263-d features
(frames, 263) as MDM, MoMask and T2M-GPT write them; a leading batch axis of 1 is fine,
and MDM's results.npy works too (pick a sample with --sample). Features must be
DENORMALISED (the new_joint_vecs values, not the model's normalised output); pass
--stats DIR with the dataset's Mean.npy and Std.npy to denormalise them here.

.bvh, .glb and .fbx outputs: the motion as rotations on fixed bones, retargeted onto the
skeleton of --rig (smpl: HumanML3D's target skeleton; mixamo, unreal, rokoko, cmu, bandai:
that rig's joint names, hierarchy and rest pose, T-pose for Mixamo), Y up. .glb is glTF 2.0
(an animated skin, metres); .fbx goes through Blender's exporter and needs Blender. BVH
is written in metres unless --units. --foot-lock pins the feet while they touch the floor
(off by default here: a conversion keeps a clip's feet as they are).
.bvh inputs: any humanoid skeleton whose joints map onto SMPL-22 by name and hierarchy
(SMPL-22, Bandai-Namco, CMU, Mixamo, Rokoko, Unreal mannequin, ...); they become 20 fps
joints or features (--to features), or another rig's BVH.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "convert",
        help="HumanML3D .npy (joints or features) <-> .bvh",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("input", type=Path, metavar="IN", help="a .npy motion or a .bvh file")
    parser.add_argument("output", type=Path, metavar="OUT", help="the .npy, .bvh, .glb or .fbx to write")
    parser.add_argument("--fps", type=int, choices=(20, 30, 60), default=None,
                        help="BVH output frame rate, resampled with slerp (default 20)")
    parser.add_argument("--units", choices=("cm", "m", "mm"), default=None,
                        help="BVH units: of the output (default m, what Blender's importer expects) "
                             "or of the input (default: guessed)")
    parser.add_argument("--euler", choices=EULER_ORDERS, default="ZXY", type=str.upper,
                        help="rotation channel order of the BVH output (default ZXY)")
    parser.add_argument("--to", choices=("joints", "features"), default=None,
                        help=".npy output: joints (frames, 22, 3) or denormalised 263-d features "
                        "(frames-1, 263) (default joints)")
    parser.add_argument("--sample", type=int, default=0, help="which sample of an MDM results.npy (default 0)")
    parser.add_argument("--stats", type=Path, default=None, metavar="DIR",
                        help="folder with Mean.npy and Std.npy: denormalise normalised feature inputs")
    parser.add_argument("--rig", choices=RIGS, default="smpl",
                        help="skeleton profile of a .bvh/.glb/.fbx output (default smpl)")
    parser.add_argument("--foot-lock", action=argparse.BooleanOptionalAction, default=False,
                        help="pin the feet while they touch the floor (default off: a conversion keeps the motion "
                             "as it is; amd generate pins them unless --no-foot-lock)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from amd_core.convert import convert

    result = convert(
        args.input,
        args.output,
        fps=args.fps,
        units=args.units or "auto",
        euler_order=args.euler,
        to=args.to,
        sample=args.sample,
        stats=args.stats,
        rig=args.rig,
        foot_lock=args.foot_lock,
    )
    print(
        f"{args.input} ({result.source_kind}, {result.frames_in} frames) -> "
        f"{result.output} ({result.frames_out} frames at {result.fps_out:g} fps)"
    )
    return 0
