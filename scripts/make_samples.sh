#!/usr/bin/env bash
# Re-makes the generated samples: the shipped 10 000-sphere tomography-like cylinders
# (data/poured_cylinder_10k_tomo.csv, monodisperse pour + perturb; data/poured_cylinder_10k_poly2.csv,
# polydisperse pour + position noise) and the three pours of different friction (hence packing
# fraction) used for the combined table of docs/samples.md. Every step is seeded: same bytes each run
# (for any --threads). Pours take minutes each (docs/samples.md lists measured times).
#   bash scripts/make_samples.sh [OUT_DIR]   (default out/samples; needs ./build/src/app/packrelax)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=./build/src/app/packrelax
out=${1:-out/samples}
threads=${THREADS:-2}
mkdir -p "$out"
tomo() {  # tomography-like: 2 % radius spread, 0.1 % d position noise
  "$bin" perturb "$1" --length-unit d --diameter 1 --polydispersity 0.02 --position-noise 0.001 --seed 1 -o "$2"
}
# The shipped sample: 10 000 acrylic beads, pour friction mu = 0.1, cylinder of 22 d.
"$bin" generate -n 10000 --container-diameter 22 --seed 1 --friction 0.1 --threads "$threads" -o "$out/pour_10k_mu0.1.csv"
tomo "$out/pour_10k_mu0.1.csv" "$out/poured_cylinder_10k_tomo.csv"
# The polydisperse sample: the same pour with 2 % spread of the bead diameters, then only centre
# noise (perturb would rewrite the poured radii): data/add_position_noise.py.
"$bin" generate -n 10000 --container-diameter 22 --seed 1 --friction 0.1 --polydispersity 0.02 --threads "$threads" \
  -o "$out/pour_10k_poly2_mu0.1.csv"
python3 data/add_position_noise.py "$out/pour_10k_poly2_mu0.1.csv" "$out/poured_cylinder_10k_poly2.csv" --noise 0.001 --seed 1
# Pours of 5000 beads in a cylinder of 18 d at three pour frictions (lower friction packs denser).
for mu in 0.02 0.1 0.6; do
  "$bin" generate -n 5000 --container-diameter 18 --seed 2 --friction "$mu" --threads "$threads" -o "$out/pour_5k_mu$mu.csv"
  tomo "$out/pour_5k_mu$mu.csv" "$out/tomo_5k_mu$mu.csv"
done
echo "samples in $out"
