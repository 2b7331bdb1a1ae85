#pragma once
// The beds of the relaxation tests, built from data/ (deterministic), and the runs that print what
// a route did on them. Shared by test_relax and the measurement program
// benchmarks/bench_frictional_bed.cpp, which compiles frictional_beds.cpp in.
#include <cstdint>

#include "model/material.hpp"
#include "model/packing.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/implicit/implicit.hpp"

namespace packrelax::beds {

// data/voropp_pack_cylinder.txt (2300 spheres, x y z in d) scaled to the bead diameter of `m`,
// perturbed like `packrelax perturb --polydispersity 0.02 --position-noise 0.001 --seed 1`, mobile
// region by the default region options (the 4 d shell: 155 mobile spheres).
Packing shipped_cylinder(const Material& m);

// data/voropp_cylinder_tomo.csv as `packrelax relax FILE --length-unit d --diameter 1` reads it
// (x y z in d, the bead diameter of `m`, the default region). data/README.md gives its provenance
// (the same construction as shipped_cylinder, written by `packrelax perturb`) and its 155 mobile
// spheres.
Packing shipped_tomography_bed(const Material& m);

// The shipped polydisperse pour (data/poured_cylinder_10k_poly2.csv, 10 000 beads, 2 % spread),
// read as `relax --length-unit d` reads it (nominal d = the median measured diameter), mobile at
// least `shell` d inside its container (8 d: 270 mobile spheres).
Packing polydisperse_crop(const Material& m, double shell);

// The static-equilibrium suite's packing (tests/relax/static_equilibrium_suite.hpp): the shipped
// cylinder cut to z < 8.5 d, perturbed (2 % polydispersity, 0.1 % d noise, `seed`), acrylic d;
// mobile = centres with r ≤ 4 d and 1.5 d ≤ z ≤ 7 d (334 mobile spheres at seed 2024).
Packing perturbed_cylinder_packing(std::uint64_t seed = 2024);

std::size_t count_mobile(const Packing& p);

// The implicit options of the frictional-bed runs: target 1e-10, no friction stage.
implicit::ImplicitOptions bed_options();

// One line on stdout: how the solve ended, wall time, iterations, ratios, contacts, frozen spheres
// (and the local patches if any). With `histories`, also its residual, polish-termination and
// polish-residual histories.
void print_summary(const char* what, const implicit::ImplicitSummary& s, double wall_seconds, bool histories = false);

// relax_implicit on `p`, printed as above.
implicit::ImplicitResult run_implicit(const char* what, const Packing& p, const Material& m,
                                      const implicit::ImplicitOptions& o = bed_options(), bool histories = false);

// relax_hybrid on `p` (silent DEM of at most 2·10⁶ steps, no signal handling, switching at
// `switch_ratio`), printed as above.
relax::HybridResult run_hybrid(const char* what, const Packing& p, const Material& m, double switch_ratio,
                               const implicit::ImplicitOptions& o = bed_options(),
                               double patch_fraction = relax::HybridOptions{}.patch_fraction, bool histories = false);

}  // namespace packrelax::beds
