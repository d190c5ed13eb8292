"""`amd generate`: a timeline of prompts -> one motion file, for scripted and batch use.

    amd generate "a person walks forward" "a person waves" --out take.bvh
    amd generate "p1" "p2" --frames 80 auto --seed 3 --steps 50 --mode fill --out take.npy
    amd generate --music song.mp3 --start 30 --seconds 20 --out dance.bvh
    amd generate "a person dances happily" --music song.wav --model dance --out dance.npy

With --music the song's excerpt is cut into segments of about 6 s, each conditioned on the
music under it (and on the prompts, when given: one for all or one per segment), with the
motion's beats steered onto the song's (--no-beat-guidance: the model alone). A model
trained without music (the default) gives way to the shipped music model, with a note.
A .bvh, .glb or .fbx dance gets the excerpt as FILE.wav beside it, so a DCC lines them up.

Outputs by suffix:
  .bvh      BVH of the --rig skeleton (default SMPL-22), metres unless --units, 20 fps unless --fps
  .glb      glTF 2.0: the --rig skeleton as an animated skin (metres), 20 fps unless --fps
  .fbx      the .glb converted by Blender's FBX exporter (needs Blender installed)
  .npy      the joints (N, 22, 3) in metres, Y up, 20 fps (as MDM and T2M-GPT write them;
            `amd convert` reads it), plus the 263-d features (N, 263), denormalised, in
            FILE_features.npy beside it

Every output holds one motion, the one the studio shows: the model's joints solved onto the
target skeleton's fixed bones (amd_core.pose), feet pinned while they touch the floor unless
--no-foot-lock.
  .amdproj  a project with one segment per prompt, each holding its motion as a take
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.generation.sampling_choice import SamplingChoice
from amd_core.skeleton_profiles.profiles import RIGS

OUTPUT_SUFFIXES = (".bvh", ".glb", ".fbx", ".npy", ".amdproj")
MUSIC_ONLY_PROMPT = "a person dances to the music"
# Sampling steps of a dance when the music model stores none: the dance model was evaluated at
# 20, and with beat guidance 20 steps follow real songs as well as 50 (Beat Align Score on the
# validation songs within 0.05 of it), in less than half the time.
MUSIC_STEPS = 20


def register(subparsers: argparse._SubParsersAction) -> None:
    # torch-free names: the parser is built for every `amd` command, and torch takes seconds to import
    from amd_core.generation.sampling_choice import GENERATION_MODES as MODES
    from amd_core.generation.sampling_choice import GUIDANCE_MODES
    from amd_core.generation.seams import SEAM_METHODS

    parser = subparsers.add_parser(
        "generate",
        help="generate motion for a timeline of prompts",
        description="Generate one continuous motion from prompts, segment by segment, with the AMD model.",
    )
    parser.add_argument("prompts", nargs="*", help="one prompt per segment, in order (optional with --music)")
    parser.add_argument("--out", required=True, type=Path, help="output file: .bvh, .glb, .fbx, .npy or .amdproj")
    parser.add_argument("--frames", nargs="+", default=["auto"], metavar="N|auto",
                        help="frames per segment (40..196 at 20 fps) or 'auto'; one value for all or one per prompt")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first segment; segment i uses seed+i")
    parser.add_argument("--steps", type=int, default=None,
                        help=f"sampling steps per segment (default: the model's, 50; with --music {MUSIC_STEPS} "
                             "unless the music model stores its own)")
    parser.add_argument("--guidance", type=float, default=None,
                        help="classifier-free guidance weight (default: the model's; the paper's is 2.5)")
    parser.add_argument("--past-guidance", type=float, default=None,
                        help="guidance weight of the segments after the first (default: the model's, or --guidance)")
    parser.add_argument("--guidance-mode", choices=GUIDANCE_MODES, default=None,
                        help="what guidance drops for its unconditional branch: text and past (paper) or only "
                             "the text (keep_past); default: the model's")
    parser.add_argument("--sampler", choices=("amd", "ddim"), default=None,
                        help="the paper's denoise/re-diffuse sampler or DDIM (default: the model's)")
    parser.add_argument("--eta", type=float, default=None, help="DDIM noise, 0..1 (default: the model's)")
    parser.add_argument("--smoothing", type=float, default=None,
                        help="temporal low-pass of each generated segment, a Gaussian's sigma in frames "
                             "(0 = off; default: the model's, 1 frame for the default model)")
    parser.add_argument("--variation", type=float, default=None, metavar="NOISE",
                        help="condition noise over the noisiest sampling steps (CADS), 0..4: how far two seeds "
                             "of one prompt differ (0 = off; default: the model's)")
    parser.add_argument("--plant-feet", type=float, default=None, metavar="SHARE",
                        help="take this share (0..1) of a planted foot's slip out of the root's travel "
                             "(0 = the model's own travel; default: the model's)")
    parser.add_argument("--snap", type=float, default=None, metavar="STRENGTH",
                        help="pull each prompt toward its nearest training captions, 0..1 (0 = as written, "
                             "1 = their embeddings only; helps prompts in unusual words, costs ones near the "
                             "captions; default: the model's, 0 for the default model)")
    parser.add_argument("--side-guidance", type=float, default=None, metavar="WEIGHT",
                        help="steer a prompt that names left or right away from the same prompt with the sides "
                             "swapped, 0..4 (0 = off; up to half again the sampling time for such prompts; "
                             "default: the model's, 1 for the default model)")
    parser.add_argument("--seam", choices=SEAM_METHODS, default=None,
                        help="how a segment joins the previous one: inertialize (blend the offset away), "
                             "prefix (inpaint the previous frames) or none (the raw model); default: the model's")
    parser.add_argument("--model", default=None,
                        help="checkpoint name or folder (default: the embedded one; with --music the music model)")
    parser.add_argument("--mode", choices=MODES, default="amd", help="AMD or one of the paper's compound baselines")
    parser.add_argument("--precision", choices=("auto", "fp32", "bf16"), default="auto",
                        help="sampling precision: auto takes bfloat16 where the hardware runs it natively "
                             "(about twice as fast, motion within a few percent), else fp32")
    parser.add_argument("--fps", type=int, default=20, help="BVH frame rate (20, 30 or 60)")
    parser.add_argument("--units", choices=("cm", "m", "mm"), default="m",
                        help="BVH units (default m, what Blender's importer expects)")
    parser.add_argument("--rig", choices=RIGS, default="smpl",
                        help="skeleton profile of a .bvh/.glb/.fbx output (default smpl; mixamo, unreal, rokoko, ...)")
    parser.add_argument("--foot-lock", action=argparse.BooleanOptionalAction, default=True,
                        help="pin the feet while they touch the floor (default on; --no-foot-lock shows them as made)")
    parser.add_argument("--to", nargs="+", default=None, metavar="X,Z[,DEG]|-",
                        help="end mark of each segment on the floor, in metres in the motion's world (it starts at "
                             "the origin facing +Z, +X on the dancer's left), optionally the facing at the end in "
                             "degrees (0 = +Z, 90 = +X); '-' for none; one value per prompt")
    parser.add_argument("--music", type=Path, default=None, metavar="SONG",
                        help="dance to this song (WAV, FLAC, OGG or MP3) with a music model such as --model dance")
    parser.add_argument("--start", type=float, default=0.0, help="with --music: where the excerpt starts, seconds")
    parser.add_argument("--seconds", type=float, default=None,
                        help="with --music: the excerpt's length in seconds (default: to the end of the song)")
    parser.add_argument("--beat-guidance", action=argparse.BooleanOptionalAction, default=None,
                        help="with --music: steer the motion's beats onto the song's while sampling (default on)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def parse_frames(values: list[str], count: int) -> list[int | None]:
    """`--frames` as one entry per prompt: a number, or None for 'auto'."""
    if len(values) not in (1, count):
        raise InvalidInputError(
            f"--frames takes one value for all prompts or one per prompt ({count}), got {len(values)}")
    parsed: list[int | None] = []
    for value in values:
        if value.lower() == "auto":
            parsed.append(None)
            continue
        try:
            parsed.append(int(value))
        except ValueError:
            raise InvalidInputError(f"--frames: {value!r} is neither a whole number nor 'auto'") from None
    return parsed * count if len(parsed) == 1 else parsed


def _write(path: Path, results, stitched, checkpoint, args) -> None:
    from amd_core.pose.pipeline import posed_motion

    suffix = path.suffix.lower()
    foot_lock = getattr(args, "foot_lock", True)
    if suffix in (".bvh", ".glb", ".fbx", ".npy"):  # the motion the studio would show for these takes
        posed = posed_motion(stitched.joints, stitched.features, stitched.seam_frames, foot_lock=foot_lock)
    if suffix in (".bvh", ".glb", ".fbx"):
        from amd_core.export import export_motion

        export_motion(path, posed.motion, rig=getattr(args, "rig", "smpl"), fps=args.fps, units=args.units,
                      foot_lock=foot_lock, features=stitched.features)
        song = getattr(args, "song_audio", None)
        if song is not None:  # the excerpt danced to, frame 0 at second 0, for the DCC's timeline
            from amd_core.export.audio import write_song_excerpt

            wav = write_song_excerpt(path.with_suffix(".wav"), song, 0.0, stitched.frames / 20)
            print(f"wrote {wav}: the song's excerpt ({args.start:g} s on, {stitched.frames / 20:.1f} s)")
    elif suffix == ".npy":
        np.save(path, posed.joints().astype(np.float32))
        np.save(path.with_name(path.stem + "_features.npy"), stitched.features.astype(np.float32))
    else:
        from amd_core.project import save_project
        from amd_core.stage import StageReport
        from amd_core.timeline import Segment, SegmentState, Settings, Status, Take, Timeline

        music = getattr(args, "music", None)
        marks = [None] * len(results) if music is not None else parse_marks(getattr(args, "to", None), len(results))
        # A music-only segment has no prompt; the studio's segments need one to show and edit.
        segments = []
        for r, frames, mark in zip(results, parse_frames(args.frames, len(results)), marks):
            # each take names the takes it continued, so the studio knows when its past is back
            take = Take(r.features, r.seed, r.prompt or MUSIC_ONLY_PROMPT,
                        stage=StageReport.from_dict(r.extra.get("stage")),
                        past=tuple(s.takes[0].id for s in segments))
            segments.append(Segment(prompt=r.prompt or MUSIC_ONLY_PROMPT, frames=frames, seed=r.seed,
                                    predicted_frames=r.duration.frames if r.duration is not None else None,
                                    status=Status(SegmentState.DONE), takes=(take,),
                                    active_take=0, follow_music=music is not None, mark=mark))
        # The sampling asked for on the command line, so the studio regenerates these segments the same way.
        sampling = SamplingChoice(steps=getattr(args, "steps", None), guidance=getattr(args, "guidance", None),
                                  sampler=getattr(args, "sampler", None), prompt_snap=getattr(args, "snap", None),
                                  side_guidance=getattr(args, "side_guidance", None))
        settings = Settings(model=args.model, model_hash=checkpoint.content_hash, sampling=sampling,
                            audio=str(Path(music).resolve()) if music is not None else None,
                            # the excerpt from --start sits at frame 0: the song starts that much earlier
                            audio_offset=-float(args.start) if music is not None else 0.0,
                            foot_lock=foot_lock)
        save_project(path, Timeline(segments, settings))


def sampling_dtype(precision: str):
    """The --precision choice as a sampling dtype (None: float32)."""
    import torch

    if precision == "bf16":
        return torch.bfloat16
    if precision == "fp32":
        return None
    from amd_core.diffusion.sampler import preferred_dtype

    return preferred_dtype("cpu")


def parse_marks(values: list[str] | None, count: int) -> list:
    """`--to` as one entry per prompt: an amd_core.stage.Mark, or None."""
    from amd_core.stage import Mark

    if values is None:
        return [None] * count
    if len(values) != count:
        raise InvalidInputError(f"--to takes one mark per prompt ({count}), '-' for none; got {len(values)}")
    return [Mark.parse(value) for value in values]


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from amd_core.generation.requests import SegmentRequest, SegmentResult
    from amd_core.generation.stitching import stitch

    if args.out.suffix.lower() not in OUTPUT_SUFFIXES:
        raise InvalidInputError(
            f"--out {args.out}: the file must end in {', '.join(OUTPUT_SUFFIXES)} to say what to write")
    if not args.out.parent.is_dir():
        raise InvalidInputError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    if args.rig != "smpl" and args.out.suffix.lower() in (".npy", ".amdproj"):
        raise InvalidInputError(f"--rig {args.rig} applies to .bvh, .glb and .fbx outputs; "
                                f"{args.out.suffix} files hold SMPL-22 motion")
    if args.out.suffix.lower() == ".fbx":
        from amd_core.export.fbx import require_blender

        require_blender()  # before minutes of generation, not after
    dance = analysis = None
    if args.music is not None:
        from amd_core.audio.background import music_features_in_background
        from amd_core.generation.dance import DancePlan
        from amd_core.motion_format import FPS

        if args.mode != "amd":
            raise InvalidInputError(f"--music generates with the AMD model itself; drop --mode {args.mode}")
        from amd_core.generation.music_model import model_for_music

        args.model, note = model_for_music(args.model)
        if note:
            print(f"note: {note}")
        from amd_core.audio.loading import load_audio

        if args.start < 0:
            raise InvalidInputError(f"--start must be >= 0 seconds, got {args.start}")
        if args.seconds is not None and args.seconds <= 0:
            raise InvalidInputError(f"--seconds must be positive, got {args.seconds}")
        args.song_audio = load_audio(args.music, start=args.start, seconds=args.seconds)  # the excerpt alone
        plan = DancePlan.of(args.song_audio, 0.0, None, args.prompts or None)
        # analysed in a child process while torch imports and the model loads here
        analysis = music_features_in_background(plan.excerpt, FPS, plan.frames)
    elif not args.prompts:
        raise InvalidInputError("give at least one prompt, or a song with --music SONG")
    else:
        args.model = args.model or "default"
        frames = parse_frames(args.frames, len(args.prompts))
        marks = parse_marks(args.to, len(args.prompts))
        if args.to is not None and args.mode != "amd":
            raise InvalidInputError(f"--to steers the AMD model itself; the {args.mode} baseline cannot follow marks")
        requests = [SegmentRequest(p, f, args.seed + i, mark=m)
                    for i, (p, f, m) in enumerate(zip(args.prompts, frames, marks))]

    # torch once the song's analysis has forked off (librosa's imports take a second longer with
    # torch loaded)
    from amd_core.checkpoint import load_checkpoint
    from amd_core.generation.baselines import generate_compound
    from amd_core.generation.generator import Generator

    # A dance from music alone embeds no prompt: the text encoder's seconds of loading are skipped.
    music_only = args.music is not None and not args.prompts
    checkpoint = load_checkpoint(args.model, load_text_encoder=not music_only)
    if music_only:
        from dataclasses import replace

        from amd_core.text.unloaded import UnloadedTextEncoder

        checkpoint = replace(checkpoint, text_encoder=UnloadedTextEncoder(
            checkpoint.config.text_encoder, checkpoint.model.config.text_dim))
    steps = args.steps
    if steps is None and args.music is not None and "steps" not in (checkpoint.config.diffusion or {}):
        steps = MUSIC_STEPS
    generator = Generator.from_checkpoint(
        checkpoint, steps=steps, guidance=args.guidance, past_guidance=args.past_guidance, sampler=args.sampler,
        guidance_mode=args.guidance_mode, eta=args.eta, seam=args.seam, smoothing=args.smoothing,
        condition_noise=args.variation, plant_feet=args.plant_feet, prompt_snap=args.snap,
        side_guidance=args.side_guidance, dtype=sampling_dtype(args.precision))
    if analysis is not None:
        requests, dance = plan.requests(analysis(), args.seed, args.beat_guidance)
        args.frames = [str(r.frames) for r in requests]
    for prompt in dict.fromkeys(r.prompt for r in requests if r.prompt):
        familiarity = generator.familiarity(prompt)
        if familiarity is not None and familiarity.warning():
            print(f"warning: {familiarity.warning()} (--snap 1 performs its nearest captions instead)")
        snapped = generator.snapped(prompt)
        if snapped is not None:
            print(f"'{prompt}' is performed toward: {snapped.describe()}")
    results = []
    bar = tqdm(total=len(requests) * generator.steps, desc="amd generate", unit="step", disable=args.no_progress)
    with bar:
        for item in generate_compound(generator, requests, args.mode):
            if isinstance(item, SegmentResult):
                results.append(item)
            else:
                bar.update(1)
                bar.set_postfix(segment=item.segment_index + 1)
    stitched = stitch(results)
    from amd_core.evaluation.reading import read_take

    for result in results:
        if result.prompt:  # what the probe makes of it, to compare with what was asked
            print(f"segment {result.segment_index + 1} '{result.prompt}' reads as: {read_take(result.features)}")
        stage = result.extra.get("stage")
        if stage is not None:
            facing = f", facing off by {stage['facing_error_degrees']:.0f} degrees" if "facing_error_degrees" in stage else ""
            print(f"segment {result.segment_index + 1}: ends {stage['end_error']:.2f} m from its mark{facing}")
            if "message" in stage:
                print(f"warning: segment {result.segment_index + 1}: {stage['message']}")
    _write(args.out, results, stitched, checkpoint, args)
    print(f"wrote {args.out}: {len(results)} segment(s), {stitched.frames} frames "
          f"({stitched.frames / 20:.1f} s) with {checkpoint.name}")
    if dance is not None and len(dance.beat_frames):
        from amd_core.generation.dance import dance_beat_align_score

        print(f"music: {dance.tempo_bpm:.0f} bpm, {len(dance.beat_frames)} beats; "
              f"Beat Align Score {dance_beat_align_score(stitched.joints, dance):.3f}")
    return 0
