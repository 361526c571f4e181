#!/usr/bin/env python3
"""Counts contact episodes in the contact dumps of in.peening (-var count 1).

pairs.dump (dump local of compute pair/gran/local id): the shot pairs whose spheres overlap at
  each sampled step. wall.dump (dump custom, thresh z < R): the shots whose centre is closer
  than R to the target plane z = 0, i.e. the shots touching the target face.
Sampled every count_n steps. An episode is a contact present at a sample and absent at the
previous sample, so each episode is counted once if it lasts at least count_n steps (the
shortest contacts of this scene last about 10 steps at 0.2 T_R; RESULTS.md checks count_n = 1
against count_n = 4). Two episodes of one pair less than count_n steps apart would merge.

Usage: count_collisions.py DIR   (reads DIR/pairs.dump and DIR/wall.dump; prints key value)
"""
import os
import sys


def snapshots(path):
    """Yields (step, list of row tuples) for each snapshot of a LAMMPS text dump."""
    with open(path) as f:
        step, rows, want = None, None, 0
        for line in f:
            if want:
                rows.append(tuple(int(float(v)) for v in line.split()))
                want -= 1
                if not want:
                    yield step, rows
                continue
            if line.startswith("ITEM: TIMESTEP"):
                step = int(next(f))
            elif line.startswith("ITEM: NUMBER OF"):
                count = int(next(f))
            elif line.startswith("ITEM: ENTRIES") or line.startswith("ITEM: ATOMS"):
                rows, want = [], count
                if not want:
                    yield step, rows


def episodes(path, key):
    new, last_step, previous, samples, peak = 0, None, set(), 0, 0
    for step, rows in snapshots(path):
        if step == last_step:  # a run segment repeats its first step
            continue
        now = {key(r) for r in rows}
        new += len(now - previous)
        previous, last_step = now, step
        samples += 1
        peak = max(peak, len(now))
    return new, samples, peak


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "."
    ss, n_pair_samples, peak_pairs = episodes(os.path.join(d, "pairs.dump"),
                                             lambda r: (min(r[0], r[1]), max(r[0], r[1])))
    st, n_wall_samples, peak_wall = episodes(os.path.join(d, "wall.dump"), lambda r: r[0])
    print(f"shot_shot_collisions {ss}")
    print(f"shot_target_collisions {st}")
    print(f"samples {n_pair_samples} {n_wall_samples}")
    print(f"max_simultaneous_contacts {peak_pairs} {peak_wall}")


if __name__ == "__main__":
    main()
