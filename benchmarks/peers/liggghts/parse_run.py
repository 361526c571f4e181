#!/usr/bin/env python3
"""Reads a LIGGGHTS screen file of in.peening and prints key value lines:
steps, simulated time, summed Loop time, particle-steps (atoms per step summed over steps,
from the thermo rows every thermo_n steps: each row stands for the thermo_n steps before it),
the same for shots in flight (downstream of the nozzle exit), and the mean of both.

Usage: parse_run.py SCREEN_FILE THERMO_N
"""
import re
import sys


def main():
    path, thermo_n = sys.argv[1], int(sys.argv[2])
    rows, loop, dt, steps, sim_time = {}, 0.0, None, None, None
    header = False
    for line in open(path):
        if line.lstrip().startswith("Step"):
            header = True
            continue
        m = re.match(r"Loop time of ([0-9.eE+-]+)", line)
        if m:
            loop += float(m.group(1))
            header = False
            continue
        m = re.match(r"SCENE .* dt ([0-9.eE+-]+) ", line)
        if m:
            dt = float(m.group(1))
        m = re.match(r"DONE steps (\d+) time ([0-9.eE+-]+)", line)
        if m:
            steps, sim_time = int(m.group(1)), float(m.group(2))
        p = line.split()
        if header and len(p) == 5 and p[0].isdigit():
            rows[int(p[0])] = (int(p[1]), int(p[2]))
    if steps is None:
        sys.exit(f"{path}: no DONE line (run failed or did not finish)")
    # Each thermo row at step s > 0 stands for steps s - thermo_n + 1 ... s (the last segment
    # row may cover fewer steps: weight by the gap to the previous row).
    keys = sorted(rows)
    atom_steps = flight_steps = 0
    for prev, s in zip(keys, keys[1:]):
        atom_steps += rows[s][0] * (s - prev)
        flight_steps += rows[s][1] * (s - prev)
    print(f"steps {steps}")
    print(f"simulated_time_s {sim_time:.6g}")
    print(f"dt_s {dt:.6g}")
    print(f"loop_time_s {loop:.4f}")
    print(f"particle_steps {atom_steps}")
    print(f"particle_steps_in_flight {flight_steps}")
    print(f"mean_atoms {atom_steps / steps:.2f}")
    print(f"mean_in_flight {flight_steps / steps:.2f}")
    print(f"peak_atoms {max(a for a, _ in rows.values())}")


if __name__ == "__main__":
    main()
