"""Build a HumanML3D-format folder from real motion capture (`amd data build`).

The folder it writes:

    new_joint_vecs/NAME.npy   (F-1, 263) float32 features, 20 fps
    new_joints/NAME.npy       (F-1, 22, 3) float32 joints the features decode to (HumanML3D's
                              convention: its reference clip has 170 rows of each)
    texts/NAME.txt            caption#word/POS ...#start#end lines (0.0#0.0 = the whole clip)
    train.txt val.txt test.txt all.txt   clip names, one a line
    Mean.npy Std.npy          statistics of the training split (HumanML3D's way)
    pairs.jsonl               consecutive segments for the autoregressive model (see pairs.py)
    dataset.json              id, licence, attribution, settings and the summary

NAME is a source clip, ``mirror-CLIP`` for its left-right mirror image (see mirror.py: the
captions swap "left" and "right"; a mirror is in its source clip's split), or ``FIRST__SECOND``
for a motion joined from two clips of one split (see transitions.py); joined motions appear in
pairs.jsonl only, never in the split lists, so single-segment training sees each clip and its
mirror once and the statistics are those of captured (and mirrored) clips. Each clip long
enough leads into `partners` clips of other contents, so the model sees every action change
into several others: the case of a timeline.

Every random choice (captions, splits, windows, transition partners) is drawn from a generator
seeded by the build seed and the clip's name, and clips are converted in a pool whose results
are taken in order, so the same source and seed give byte-identical folders.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import shutil
import zlib
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from amd_core.data import bandai, deepmimic
from amd_core.data.captions import captions_for_clip, clip_seed
from amd_core.data.clips import TARGET_FPS, SourceClip
from amd_core.data.mirror import mirror_caption, mirror_joints, mirror_label, mirrored_name
from amd_core.data.pairs import MotionSpan, Pair, write_pairs
from amd_core.data.pos_tags import token_string
from amd_core.data.splits import SPLIT_NAMES, split_clips
from amd_core.data.statistics import mean_and_std
from amd_core.data.transitions import BLEND_FRAMES, join
from amd_core.data.windows import MAX_FRAMES, MIN_FRAMES, REPETITIVE_CONTENTS, window_chain
from amd_core.errors import AmdError, FileFormatError, InvalidInputError
from amd_core.features import canonical_joints_to_features, canonicalize_joints, features_to_joints

BUILDER_VERSION = 4  # 3: twelve or more phrasings per trained action, men and women as subjects, six captions a clip;
# 4: waves also said without the word "wave" (a hand swaying side to side, rocking to and fro)
DEFAULT_PARTNERS = 2
OUTPUT_NAMES = (
    "new_joint_vecs", "new_joints", "texts", "train.txt", "val.txt", "test.txt", "all.txt",
    "Mean.npy", "Std.npy", "pairs.jsonl", "dataset.json",
)  # fmt: skip


@dataclass(frozen=True)
class SourceKind:
    """How to find and read the clips of one kind of source."""

    find: Callable[[Path], tuple[list[SourceClip], list[Path]]]
    load: Callable[[SourceClip], np.ndarray]  # SMPL-22 joints (F, 22, 3) at 20 fps, metres, Y up
    licence: str
    attribution: str


SOURCES: dict[str, SourceKind] = {
    "bandai": SourceKind(bandai.find_clips, bandai.load_joints, bandai.LICENCE, bandai.ATTRIBUTION),
    "deepmimic": SourceKind(deepmimic.find_clips, deepmimic.load_joints, deepmimic.LICENCE, deepmimic.ATTRIBUTION),
}


@dataclass(frozen=True)
class ConvertedMotion:
    """A motion through the HumanML3D pipeline."""

    name: str
    canonical: np.ndarray  # (F, 22, 3) float64: retargeted, floored, at the origin, facing +Z
    features: np.ndarray  # (F-1, 263) float32
    joints: np.ndarray  # (F-1, 22, 3) float32, decoded from the features

    @property
    def rows(self) -> int:
        return int(self.features.shape[0])


@dataclass
class BuildSummary:
    """What a build made; printed at the end and stored in dataset.json."""

    source: str
    seed: int
    clips: int = 0
    mirrored: int = 0
    frames: int = 0
    captions: int = 0
    window_pairs: int = 0
    transition_pairs: int = 0
    transitions: int = 0
    short_clips: int = 0
    splits: dict[str, int] = field(default_factory=dict)
    pairs_per_split: dict[str, int] = field(default_factory=dict)
    contents: dict[str, int] = field(default_factory=dict)
    styles: dict[str, int] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)

    @property
    def hours(self) -> float:
        return self.frames / TARGET_FPS / 3600.0

    def to_json(self) -> dict:
        return {
            "clips": self.clips, "mirrored_clips": self.mirrored, "frames": self.frames, "hours": round(self.hours, 4),
            "captions": self.captions, "pairs": {"window": self.window_pairs, "transition": self.transition_pairs},
            "joined_motions": self.transitions, "clips_under_min_frames": self.short_clips,
            "splits": self.splits, "pairs_per_split": self.pairs_per_split,
            "contents": self.contents, "styles": self.styles, "skipped": self.skipped,
        }  # fmt: skip

    def table(self) -> str:
        lines = [
            f"source {self.source}, seed {self.seed}",
            f"clips        {self.clips} ({self.hours:.2f} h at 20 fps; {self.short_clips} under {MIN_FRAMES} frames)"
            + (f", and {self.mirrored} mirrored" if self.mirrored else ""),
            f"captions     {self.captions}",
            f"pairs        {self.window_pairs + self.transition_pairs} ({self.window_pairs} windows of one clip, "
            f"{self.transition_pairs} transitions between clips)",
            "splits       " + ", ".join(f"{s} {self.splits.get(s, 0)} clips / {self.pairs_per_split.get(s, 0)} pairs" for s in SPLIT_NAMES),
            "contents     " + ", ".join(f"{k} {v}" for k, v in self.contents.items()),
            "styles       " + ", ".join(f"{k} {v}" for k, v in self.styles.items()),
        ]
        if self.skipped:
            lines.append(f"skipped      {len(self.skipped)}: " + ", ".join(self.skipped))
        return "\n".join(lines)


def convert(name: str, joints: np.ndarray) -> ConvertedMotion:
    """Joints (F, 22, 3) at 20 fps through the full HumanML3D pipeline."""
    canonical = canonicalize_joints(joints)
    features = canonical_joints_to_features(canonical)
    decoded = features_to_joints(features).astype(np.float32)
    return ConvertedMotion(name, canonical, features, decoded)


@dataclass(frozen=True)
class _Failure:
    """A user-facing error raised in a worker, sent back as plain values: FileFormatError's
    constructor takes (path, problem), so the pool could not unpickle the error itself (and
    would wait forever for a result)."""

    path: str | None
    problem: str
    line: int | None

    @classmethod
    def of(cls, error: AmdError) -> "_Failure":
        if isinstance(error, FileFormatError):
            return cls(error.path, error.problem, error.line)
        return cls(None, str(error), None)

    def error(self) -> AmdError:
        if self.path is None:
            return InvalidInputError(self.problem)
        return FileFormatError(self.path, self.problem, self.line)


def _convert_clip(job: tuple[str, SourceClip, bool]) -> list[ConvertedMotion] | _Failure:
    """The clip, and its mirror image when asked for (the source is read once for both)."""
    kind, clip, mirror = job
    try:
        joints = SOURCES[kind].load(clip)
        motions = [convert(clip.name, joints)]
        if mirror:
            motions.append(convert(mirrored_name(clip.name), mirror_joints(joints)))
        return motions
    except AmdError as error:
        return _Failure.of(error)


def _convert_joined(job: tuple[str, np.ndarray]) -> ConvertedMotion | _Failure:
    name, joints = job
    try:
        return convert(name, joints)
    except AmdError as error:
        return _Failure.of(error)


def _rng(seed: int, purpose: str, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(purpose.encode()), zlib.crc32(name.encode("utf-8"))])


def _prepare_output(out: Path, overwrite: bool) -> None:
    present = [name for name in OUTPUT_NAMES if (out / name).exists()]
    if present and not overwrite:
        raise InvalidInputError(
            f"{out} already holds a dataset ({', '.join(present[:4])}...); choose another --out or pass --overwrite"
        )
    for name in present:
        target = out / name
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    for folder in ("new_joint_vecs", "new_joints", "texts"):
        (out / folder).mkdir(parents=True, exist_ok=True)


def _format_seconds(frames: int) -> str:
    return repr(round(frames / TARGET_FPS, 2))


def _write_motion(out: Path, motion: ConvertedMotion) -> None:
    np.save(out / "new_joint_vecs" / f"{motion.name}.npy", motion.features)
    np.save(out / "new_joints" / f"{motion.name}.npy", motion.joints)


def _write_texts(out: Path, name: str, spans: Sequence[tuple[Sequence[str], int, int]]) -> int:
    """texts/NAME.txt: a line per caption; spans (captions, start row, end row), (.., 0, 0) = whole."""
    lines = []
    for captions, start, end in spans:
        for caption in captions:
            lines.append(f"{caption}#{token_string(caption)}#{_format_seconds(start)}#{_format_seconds(end)}")
    (out / "texts" / f"{name}.txt").write_text("".join(line + "\n" for line in lines), encoding="utf-8")
    return len(lines)


def _map(function, jobs: list, pool, description: str, progress: bool):
    """Results of `function` over `jobs`, in job order (so output never depends on timing)."""
    bar = tqdm(total=len(jobs), desc=description, unit="motion", disable=not progress, dynamic_ncols=True)
    results = map(function, jobs) if pool is None else pool.imap(function, jobs, chunksize=4)
    try:
        for result in results:
            if isinstance(result, _Failure):
                raise result.error()
            yield result
            bar.update()
    finally:
        bar.close()


def _window_pairs(clip: SourceClip, motion: ConvertedMotion, captions: list[str], split: str, seed: int) -> list[Pair]:
    if clip.content not in REPETITIVE_CONTENTS or motion.rows < 2 * MIN_FRAMES:
        return []
    chain = window_chain(motion.rows, _rng(seed, "windows", clip.name))
    segments = [MotionSpan(clip.name, start, end, tuple(captions)) for start, end in chain]
    return [Pair("window", split, a, b) for a, b in zip(segments[:-1], segments[1:])]


def _transition_plan(
    clips: dict[str, SourceClip], motions: dict[str, ConvertedMotion], splits: dict[str, list[str]], seed: int,
    partners: int,
) -> list[tuple[str, str, str]]:
    """(split, first, second): each clip long enough leads into `partners` clips of other contents, same split."""
    plan = []
    for split in SPLIT_NAMES:
        # The cut keeps MIN_FRAMES rows on each side (and a frame after it for the velocity).
        leads = [n for n in splits[split] if len(motions[n].canonical) >= MIN_FRAMES + 2]
        follows = [n for n in splits[split] if len(motions[n].canonical) >= MIN_FRAMES + 1]
        for first in leads:
            others = [n for n in follows if clips[n].content != clips[first].content]
            if others:
                picks = _rng(seed, "partner", first).choice(len(others), size=min(partners, len(others)), replace=False)
                plan += [(split, first, others[int(i)]) for i in picks]
    return plan


def _joined_joints(first: ConvertedMotion, second: ConvertedMotion, blend: int) -> tuple[np.ndarray, int]:
    """Joints of `first` running into `second`, trimmed to at most 196 rows per segment, and the seam row."""
    transition = join(first.canonical, second.canonical, blend, before=MIN_FRAMES, after=MIN_FRAMES)
    rows = len(transition.joints) - 1
    start = max(0, transition.seam - MAX_FRAMES)
    end = min(rows, transition.seam + MAX_FRAMES)
    return transition.joints[start:end + 1], transition.seam - start


def build_dataset(
    source: str,
    source_path: Path,
    out: Path,
    seed: int = 0,
    *,
    workers: int = 2,
    include: Callable[[SourceClip], bool] | None = None,
    overwrite: bool = False,
    progress: bool = True,
    blend: int = BLEND_FRAMES,
    mirror: bool = True,
    partners: int = DEFAULT_PARTNERS,
) -> BuildSummary:
    """Convert every clip of `source_path` into the HumanML3D-format folder `out` (module docstring)."""
    if source not in SOURCES:
        raise InvalidInputError(f"unknown source {source!r}; choose one of {', '.join(SOURCES)}")
    if partners < 1:
        raise InvalidInputError(f"each clip needs at least one transition partner, got --partners {partners}")
    kind = SOURCES[source]
    clips_found, orphans = kind.find(Path(source_path))
    chosen = [clip for clip in clips_found if include is None or include(clip)]
    if not chosen:
        raise InvalidInputError(f"no {source} clips found in {source_path}" + (" matching the selection" if clips_found else ""))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _prepare_output(out, overwrite)
    # spawn, not fork: the parent may hold torch or BLAS threads that a fork would copy mid-state.
    pool = multiprocessing.get_context("spawn").Pool(workers) if workers > 1 else None
    try:
        return _build(source, kind, chosen, orphans, out, seed, pool, progress, blend, mirror, partners)
    finally:
        if pool is not None:
            pool.terminate()


def _build(
    source: str, kind: SourceKind, chosen: list[SourceClip], orphans: list[Path], out: Path, seed: int,
    pool, progress: bool, blend: int, mirror: bool, partners: int,
) -> BuildSummary:
    summary = BuildSummary(source=source, seed=seed, skipped=sorted(p.name for p in orphans))
    clips = {clip.name: clip for clip in chosen}
    motions: dict[str, ConvertedMotion] = {}
    captions: dict[str, list[str]] = {}
    mirror_of: dict[str, str] = {}
    for converted in _map(_convert_clip, [(source, clip, mirror) for clip in chosen], pool, "clips", progress):
        original = clips[converted[0].name]
        original_captions = captions_for_clip(original.content, original.style, clip_seed(seed, original.name))
        for motion in converted:
            if motion.name == original.name:
                clip, clip_captions = original, original_captions
                summary.frames += motion.rows
                summary.short_clips += motion.rows < MIN_FRAMES
            else:
                clip = dataclasses.replace(original, name=motion.name, content=mirror_label(original.content))
                clip_captions = [mirror_caption(c) for c in original_captions]
                clips[clip.name] = clip
                mirror_of[clip.name] = original.name
                summary.mirrored += 1
            motions[motion.name] = motion
            captions[clip.name] = clip_captions
            _write_motion(out, motion)
            summary.captions += _write_texts(out, clip.name, [(clip_captions, 0, 0)])

    # A mirror goes where its clip goes, so no side of a capture is on both sides of a split.
    splits = split_clips(((c.name, c.content) for c in chosen), seed)
    split_of = {name: split for split in SPLIT_NAMES for name in splits[split]}
    for name, original in mirror_of.items():
        splits[split_of[original]].append(name)
    splits = {split: sorted(names) for split, names in splits.items()}
    for split in SPLIT_NAMES:
        (out / f"{split}.txt").write_text("".join(f"{name}\n" for name in splits[split]), encoding="utf-8")
    (out / "all.txt").write_text("".join(f"{name}\n" for name in sorted(clips)), encoding="utf-8")
    mean, std = mean_and_std([motions[name].features for name in splits["train"]])
    np.save(out / "Mean.npy", mean)
    np.save(out / "Std.npy", std)

    pairs: list[Pair] = []
    for split in SPLIT_NAMES:
        for name in splits[split]:
            pairs += _window_pairs(clips[name], motions[name], captions[name], split, seed)
    plan = _transition_plan(clips, motions, splits, seed, partners)
    seams: dict[str, tuple[str, str, str, int]] = {}
    jobs = []
    for split, first, second in plan:
        joined, seam = _joined_joints(motions[first], motions[second], blend)
        name = f"{first}__{second}"
        seams[name] = (split, first, second, seam)
        jobs.append((name, joined))
    for motion in _map(_convert_joined, jobs, pool, "transitions", progress):
        split, first, second, seam = seams[motion.name]
        _write_motion(out, motion)
        _write_texts(out, motion.name, [(captions[first], 0, seam), (captions[second], seam, motion.rows)])
        pairs.append(
            Pair("transition", split, MotionSpan(motion.name, 0, seam, tuple(captions[first])),
                 MotionSpan(motion.name, seam, motion.rows, tuple(captions[second])))
        )
    write_pairs(out / "pairs.jsonl", pairs)

    summary.clips = len(chosen)
    summary.transitions = len(jobs)
    summary.window_pairs = sum(p.kind == "window" for p in pairs)
    summary.transition_pairs = sum(p.kind == "transition" for p in pairs)
    summary.splits = {split: len(splits[split]) for split in SPLIT_NAMES}
    summary.pairs_per_split = {split: sum(p.split == split for p in pairs) for split in SPLIT_NAMES}
    summary.contents = dict(sorted(Counter(c.content for c in chosen).items()))
    summary.styles = dict(sorted(Counter(c.style for c in chosen).items()))
    info = {
        "id": f"{source}-hml3d-seed{seed}-v{BUILDER_VERSION}",
        "source": source, "seed": seed, "builder_version": BUILDER_VERSION,
        "license": kind.licence, "attribution": kind.attribution,
        "fps": TARGET_FPS, "min_frames": MIN_FRAMES, "max_frames": MAX_FRAMES, "blend_frames": blend,
        "mirrored": mirror, "transition_partners": partners,
        "summary": summary.to_json(),
    }  # fmt: skip
    (out / "dataset.json").write_text(json.dumps(info, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return summary
