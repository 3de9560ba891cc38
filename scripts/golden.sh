#!/usr/bin/env bash
# Writes the CLI's result files for a fixed set of inputs into DIR, so that two builds can be
# compared byte for byte (tests/suite/golden.rs compares against the copy in fixtures/golden/).
# Usage: scripts/golden.sh BINARY DIR
set -euo pipefail
bin="$1"; out="$2"
cd "$(dirname "$0")/.."
rm -rf "$out"; mkdir -p "$out"
"$bin" analyse -q fixtures/three_frames.dump --out "$out/three_frames"
"$bin" analyse -q fixtures/walled_1500.dump --out "$out/walled" --l 4,6,8 --w --neighbours knn:12 --positions
"$bin" analyse -q fixtures/fcc_4.dump --out "$out/fcc" --bins 150 --rmax 2d --neighbours first-min
"$bin" analyse -q fixtures/three_frames.dump --json > "$out/three_frames.json"
"$bin" analyse fixtures/three_frames.dump fixtures/fcc_4.dump > "$out/text.txt"
"$bin" run -q --model hertz --restitution 0.5 --grow-every 20 --seeds 2 \
  --set particles.count=150 --set growth.grow_steps=4000 --set growth.alpha_target=0.4 \
  --set "output.milestones=[0.2, 0.4]" --out "$out/study"
# Both decks of a small scene (cohesive, so LAMMPS refuses it: the LAMMPS deck is of the
# non-cohesive variant), with its data file.
"$bin" export liggghts -q --set particles.count=30 --set contact.model=hertz+sjkr --out "$out/export_liggghts"
"$bin" export lammps -q --set particles.count=30 --set particles.initial_speed_m_s=0.1 --out "$out/export_lammps"
# What is not a function of the inputs (wall times, the runs' own folders) is left out.
rm -rf "$out/study/runs" "$out/study/charts"/*.png "$out/study/study.json" "$out/study/report.html"
"$bin" plot "$out/three_frames/summary.json" --x phi_nominal --y peak_g,z_mean,q6_mean,q6_averaged_mean,q4_global,first_min_r_over_d --out "$out/plot"
rm -f "$out/plot"/*.png
