#!/usr/bin/env python3
"""Whole frames of several `gridrt` binaries, alternated, with per-pass ratios and a PNG check.

    scripts/compare_frames.py [--rounds N] [--out DIR] [--scenes DIR] [--only a,b] BIN... NEW

Renders frames 0..4 at 1024x1024 of the built-in scene, Sibenik, the bunny and the 203k dragon
(`--stats`, and `--bounces 0` where the binary's `render --help` lists it) with
each binary in turn per scene, for N rounds (default 3), so that load drifts hit every binary
alike. Prints, per scene, each pass group's GPU ms (the mean over rounds of the median over
frames 1-3; frame 0 warms the caches) and the last binary's speedup over each other one, then
compares every PNG with the first binary's first round byte for byte. Build the older binaries
from a second worktree (`git worktree add --detach DIR COMMIT`, `cargo build --release`) and
copy them out, since BENCHMARKS.md's "before and after" tables come from one session.
Scenes come from --scenes, else $GRIDRT_SCENES, else ../shared/scenes; missing ones are skipped
with a note.
"""

import argparse
import collections
import filecmp
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

SCENES = {
    "builtin": None,
    "sibenik": "sibenik/sibenik.obj",
    "bunny": "bunny/bunny.obj",
    "dragon": "dragon/dragon_203k.obj",
}
ROWS = ["triangle setup", "camera grid build", "primary trace", "shadow passes", "shading"]


def group(name):
    return "shadow passes" if name.startswith(("light grid", "shadow")) else name


def takes_bounces(binary):
    """Whether `binary render` has `--bounces` (binaries from before it trace none)."""
    help_text = subprocess.run([binary, "render", "--help"], capture_output=True, text=True)
    return "--bounces" in help_text.stdout


def render(binary, scene_path, stats, out_pattern, bounces_flag):
    args = [binary, "render"] + ([str(scene_path)] if scene_path else [])
    args += ["--frames", "0..4", "--size", "1024x1024", "--stats", str(stats), "--quiet",
             "--out", str(out_pattern)] + (["--bounces", "0"] if bounces_flag else [])
    run = subprocess.run(args, stderr=subprocess.PIPE, text=True)
    if run.returncode != 0:
        print(f"note: {binary} failed on {scene_path or 'the built-in scene'}:\n{run.stderr}",
              file=sys.stderr)
    return run.returncode == 0


def frame_groups(stats):
    per = collections.defaultdict(list)
    for line in stats.read_text().splitlines():
        frame = json.loads(line)
        if frame["frame"] == 0:
            continue
        sums = collections.defaultdict(float)
        for name, ms in frame["stats"]["pass_ms"]:
            sums[group(name)] += ms
            sums["whole frame"] += ms
        sums["build + primary + shading"] = (
            sums["camera grid build"] + sums["primary trace"] + sums["shading"])
        for key, ms in sums.items():
            per[key].append(ms)
    return {key: statistics.median(values) for key, values in per.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("binaries", nargs="+", help="gridrt binaries, the newest last")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("compare_frames_out"))
    parser.add_argument("--scenes", type=Path,
                        default=Path(os.environ.get("GRIDRT_SCENES", "../shared/scenes")))
    parser.add_argument("--only", help="comma-separated subset of " + ",".join(SCENES))
    args = parser.parse_args()
    names = args.only.split(",") if args.only else list(SCENES)
    unknown = [n for n in names if n not in SCENES]
    if unknown:
        parser.error(f"unknown scene(s) {', '.join(unknown)}; known: {', '.join(SCENES)}")
    labels = [f"{i}_{Path(b).name}" for i, b in enumerate(args.binaries)]
    args.out.mkdir(parents=True, exist_ok=True)
    scenes = {}
    for name in names:
        path = args.scenes / SCENES[name] if SCENES[name] else None
        if path and not path.exists():
            print(f"note: skipping {name}: {path} not found", file=sys.stderr)
            continue
        scenes[name] = path
    bounces_flags = {binary: takes_bounces(binary) for binary in args.binaries}
    ran = collections.defaultdict(list)
    for r in range(args.rounds):
        for name, path in scenes.items():
            for binary, label in zip(args.binaries, labels):
                stats = args.out / f"{name}_{label}_r{r}.jsonl"
                stats.unlink(missing_ok=True)
                out_pattern = args.out / f"{name}_{label}_r{r}_####.png"
                if render(binary, path, stats, out_pattern, bounces_flags[binary]):
                    ran[(name, label)].append(frame_groups(stats))
    differ = compared = 0
    for name in scenes:
        header = " | ".join(labels) + " | " + " | ".join(f"vs {l}" for l in labels[:-1])
        print(f"\n| {name} | {header} |")
        print("|---" * (2 * len(labels)) + "|")
        means = {}
        for label in labels:
            rounds = ran[(name, label)]
            keys = set().union(*rounds) if rounds else set()
            means[label] = {k: statistics.mean(r[k] for r in rounds if k in r) for k in keys}
        for row in ROWS + ["build + primary + shading", "whole frame"]:
            values = [means[l].get(row) for l in labels]
            if all(v is None for v in values):
                continue
            cells = [f"{v:.1f}" if v is not None else "-" for v in values]
            last = values[-1]
            ratios = [f"{v / last:.2f}x" if v and last else "-" for v in values[:-1]]
            print(f"| {row} | " + " | ".join(cells + ratios) + " |")
        for reference in sorted(args.out.glob(f"{name}_{labels[0]}_r0_*.png")):
            frame = reference.name.rsplit("_", 1)[1]
            for label in labels:
                for r in range(args.rounds):
                    other = args.out / f"{name}_{label}_r{r}_{frame}"
                    if other == reference or not other.exists():
                        continue
                    compared += 1
                    if not filecmp.cmp(reference, other, shallow=False):
                        differ += 1
                        print(f"PNG differs: {other} vs {reference}")
    print(f"\n{compared} PNGs compared with the first binary's first round, {differ} differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
