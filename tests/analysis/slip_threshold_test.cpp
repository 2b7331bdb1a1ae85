// The definition of q (model/slip_threshold.hpp) on hand-built contacts, its independence of the
// route's own `sliding` flag, the q(ε) scan, and where z_DE and the raw-data g_z warning come from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "analysis/analysis.hpp"
#include "lattices.hpp"
#include "model/slip_threshold.hpp"

namespace packrelax::analysis {
namespace {

constexpr double kEps = kSlipThresholdEpsilon;

ContactRecord contact_at(double fn, double mobilisation, double mu) {
  ContactRecord c;
  c.i = 0;
  c.j = 1;
  c.normal = Vec3(0, 0, 1);
  c.normal_force = fn;
  c.tangential_force = Vec3(0.6, 0.8, 0) * (mobilisation * mu * fn);
  return c;
}

TEST(SlipThreshold, OnJustInsideJustOutsideAndBeyondTheCone) {
  const double mu = 0.28, fn = 3.7e-2;
  EXPECT_GT(kEps, 0.0);
  EXPECT_LT(kEps, 1e-3);
  // On the cone, and outside it (a contact whose dashpot adds to the capped spring).
  EXPECT_TRUE(at_slip_threshold(contact_at(fn, 1.0, mu), mu));
  EXPECT_TRUE(at_slip_threshold(contact_at(fn, 1.0 + 1e-3, mu), mu));
  // Inside the cone by less than ε of the cap: it cannot hold an extra load above the state's
  // resolution, so it is at the threshold.
  EXPECT_TRUE(at_slip_threshold(contact_at(fn, 1.0 - 0.5 * kEps, mu), mu));
  // Inside by more than ε: it holds extra tangential load, it is below the threshold.
  EXPECT_FALSE(at_slip_threshold(contact_at(fn, 1.0 - 2.0 * kEps, mu), mu));
  EXPECT_FALSE(at_slip_threshold(contact_at(fn, 0.5, mu), mu));
  // The band is relative to the cap: the same for weak and strong contacts.
  EXPECT_TRUE(at_slip_threshold(contact_at(1e-9, 1.0 - 0.5 * kEps, mu), mu));
  EXPECT_FALSE(at_slip_threshold(contact_at(1e-9, 1.0 - 2.0 * kEps, mu), mu));
  // No normal force: no cone, never at the threshold.
  ContactRecord open = contact_at(0.0, 0.0, mu);
  open.tangential_force = Vec3(1e-3, 0, 0);
  EXPECT_FALSE(at_slip_threshold(open, mu));
  // Frictionless: no tangential load can be held at all.
  EXPECT_TRUE(at_slip_threshold(contact_at(fn, 0.0, 0.0), 0.0));
  // An explicit ε.
  EXPECT_TRUE(at_slip_threshold(contact_at(fn, 0.995, mu), mu, 1e-2));
  EXPECT_FALSE(at_slip_threshold(contact_at(fn, 0.995, mu), mu, 1e-3));
  EXPECT_DOUBLE_EQ(contact_mobilisation(0.14, 1.0, 0.28), 0.5);
  EXPECT_TRUE(std::isinf(contact_mobilisation(1.0, 0.0, 0.28)));
  EXPECT_EQ(contact_mobilisation(0.0, 0.0, 0.28), 0.0);
}

// A simple-cubic bed with a fixed shell whose contacts sit at known mobilisations: 10 % on the
// cone, 10 % just inside the ε band, 10 % just outside it, the rest well inside.
StaticState bed_with_known_mobilisation() {
  auto pts = test::lattice_points(test::Lattice::SC, 12, 1.0);
  StaticState s = test::make_state(pts, 1.0, 2.0, true, 1e-3);
  s.has_forces = true;
  s.material.friction = 0.28;
  const double mu = s.material.friction;
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    const std::size_t k = c % 10;
    const double m = k == 0 ? 1.0 : k == 1 ? 1.0 - 0.5 * kEps : k == 2 ? 1.0 - 2.0 * kEps : 0.3 + 0.05 * double(k);
    auto& ct = s.contacts[c];
    ct.normal_force = 1.0 + 0.1 * double(c % 7);
    ct.tangential_force = Vec3(1, 0, 0) * (m * mu * ct.normal_force);
    ct.mobilisation = m;
  }
  return s;
}

std::size_t in_scope_count(const StaticState& s) {
  std::size_t n = 0;
  for (const auto& c : s.contacts) n += s.mobility[c.i] == Mobility::Mobile || s.mobility[c.j] == Mobility::Mobile;
  return n;
}

std::size_t in_scope_at_threshold(const StaticState& s) {
  std::size_t n = 0;
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    const auto& ct = s.contacts[c];
    const bool scope = s.mobility[ct.i] == Mobility::Mobile || s.mobility[ct.j] == Mobility::Mobile;
    n += scope && (c % 10) < 2;
  }
  return n;
}

AnalysisOptions quick_options() {
  AnalysisOptions o;
  o.cluster.l_min = 2;
  o.cluster.l_max = 4;
  o.cluster.l_step = 1;
  return o;
}

bool has_warning(const AnalysisResult& r, const std::string& part) {
  return std::any_of(r.warnings.begin(), r.warnings.end(),
                     [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

TEST(SlipThreshold, QIsTheDefinitionAppliedToTheForces) {
  const StaticState s = bed_with_known_mobilisation();
  const AnalysisResult r = analyze(s, quick_options());
  const double expected = double(in_scope_at_threshold(s)) / double(in_scope_count(s));
  ASSERT_GT(in_scope_at_threshold(s), 0u);
  EXPECT_DOUBLE_EQ(r.q, expected);
  EXPECT_DOUBLE_EQ(r.z_iso, isostatic_z(expected));
}

// One state, classified the same whichever route produced it and whatever `sliding` flags it
// carries: q depends on the forces only. The flag fraction is a cross-check, and a mismatch with
// the forces is reported.
TEST(SlipThreshold, SameStateSameQWhicheverRouteAndFlags) {
  const StaticState base = bed_with_known_mobilisation();
  const AnalysisResult ref = analyze(base, quick_options());
  std::mt19937_64 rng(7);
  for (const char* route : {"explicit", "implicit", "hybrid"}) {
    for (int flags = 0; flags < 4; ++flags) {
      StaticState s = base;
      s.route = route;
      for (std::size_t c = 0; c < s.contacts.size(); ++c) {
        auto& ct = s.contacts[c];
        switch (flags) {
          case 0: ct.sliding = false; break;                          // the route saw no slip
          case 1: ct.sliding = true; break;                           // every contact flagged
          case 2: ct.sliding = (rng() & 1) != 0; break;               // unrelated flags
          case 3: ct.sliding = at_slip_threshold(ct, s.material.friction); break;  // the definition
        }
      }
      const AnalysisResult r = analyze(s, quick_options());
      EXPECT_EQ(r.q, ref.q) << route << " flags " << flags;
      ASSERT_EQ(r.q_scan.size(), ref.q_scan.size());
      for (std::size_t k = 0; k < r.q_scan.size(); ++k) EXPECT_EQ(r.q_scan[k].second, ref.q_scan[k].second);
      const bool agree = r.q_sliding_flag == r.q;
      EXPECT_EQ(flags == 3, agree) << route << " flags " << flags;
      EXPECT_EQ(has_warning(r, "sliding flags give q"), !agree) << route << " flags " << flags;
    }
  }
}

TEST(SlipThreshold, ScanOfQAgainstEpsilonIsWrittenAndMonotone) {
  const StaticState s = bed_with_known_mobilisation();
  const AnalysisResult r = analyze(s, quick_options());
  const Table& t = r.q_scan_table;
  ASSERT_EQ(t.name, "q_scan");
  ASSERT_EQ(t.size(), r.options.q_epsilon_scan.size());
  EXPECT_NE(std::find(r.tables().begin(), r.tables().end(), &t), r.tables().end());
  const auto eps = t.column("epsilon"), q = t.column("q"), at = t.column("at_threshold"), n = t.column("contacts");
  const double n_scope = double(in_scope_count(s));
  for (std::size_t k = 0; k < t.size(); ++k) {
    EXPECT_EQ(n[k], n_scope);
    EXPECT_DOUBLE_EQ(q[k], at[k] / n_scope);
    if (k > 0) {
      EXPECT_GT(eps[k], eps[k - 1]);
      EXPECT_GE(q[k], q[k - 1]);
    }
  }
  // The three populations: on the cone (any ε ≥ 0), inside the band at ε, just outside it at 2ε.
  const auto q_at = [&](double e) {
    for (std::size_t k = 0; k < t.size(); ++k)
      if (eps[k] >= e) return q[k];
    return std::nan("");
  };
  EXPECT_NEAR(q.front(), 0.1, 0.02);
  EXPECT_EQ(q_at(kEps), r.q);
  EXPECT_NEAR(q_at(10 * kEps), r.q + 0.1, 0.02);
  EXPECT_EQ(eps.front(), 0.0);
  EXPECT_LE(eps[1], 1e-15);
  EXPECT_GE(eps.back(), 0.1);
}

// A bed whose input centres carry Gaussian errors of `noise` d per axis (an FCC lattice: 12
// neighbours at d) and whose relaxed positions are the exact lattice.
StaticState relaxed_fcc_with_noisy_input(double noise, bool relaxed) {
  auto exact = test::lattice_points(test::Lattice::FCC, 8, 1.0);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, noise);
  std::vector<Vec3> noisy = exact;
  for (auto& p : noisy) p += Vec3(g(rng), g(rng), g(rng));
  StaticState s = test::make_state(relaxed ? exact : noisy, 1.0, 0.0, relaxed, 1e-6);
  s.initial_positions = noisy;
  s.has_forces = relaxed;
  s.route = relaxed ? "explicit" : "raw";
  return s;
}

AnalysisOptions hull_options() {
  AnalysisOptions o = quick_options();
  o.margin = 2.5;
  return o;
}

TEST(ZDe, IsFittedOnTheInputGeometryNotOnRelaxedPositions) {
  const double noise = 0.003;
  const AnalysisResult raw = analyze(relaxed_fcc_with_noisy_input(noise, false), hull_options());
  const AnalysisResult relaxed = analyze(relaxed_fcc_with_noisy_input(noise, true), hull_options());
  ASSERT_EQ(raw.erf.status, FitStatus::Converged);
  ASSERT_EQ(relaxed.erf.status, FitStatus::Converged);
  // The noise smears the 12 contacts of the lattice: the deconvolution recovers them.
  EXPECT_NEAR(raw.z_de(), 12.0, 0.6);
  // The relaxed state (exact lattice, no centre pair closer than d) reports its input's z_DE.
  EXPECT_DOUBLE_EQ(relaxed.z_de(), raw.z_de());
  EXPECT_GT(relaxed.z_de_references, 0.0);
  // Without its input geometry a relaxed state has no z_DE, and says why.
  StaticState s = relaxed_fcc_with_noisy_input(noise, true);
  s.initial_positions.clear();
  const AnalysisResult none = analyze(s, hull_options());
  EXPECT_TRUE(std::isnan(none.z_de()));
  EXPECT_TRUE(std::any_of(none.unavailable.begin(), none.unavailable.end(),
                          [](const auto& u) { return u.first == "z_de"; }));
  EXPECT_TRUE(none.erf_curve.empty());
}

// The "max g_z at the edge of its window" warning describes raw data (contacts smeared over the
// window by centre errors); it is never raised on a relaxed state.
TEST(ZDe, RawDataGzWarningOnlyOnRawStates) {
  const double noise = 0.02;  // the contacts are smeared over the whole g_z window
  const AnalysisResult raw = analyze(relaxed_fcc_with_noisy_input(noise, false), hull_options());
  ASSERT_GT(raw.gz.x_at_max, 0.95 * raw.options.gz_x_window);
  EXPECT_TRUE(has_warning(raw, "typical of raw, unrelaxed data"));
  // A relaxed state with the same geometry (its contacts recorded, with forces).
  StaticState s = relaxed_fcc_with_noisy_input(noise, false);
  StaticState with_forces = test::make_state(s.positions, 1.0, 0.0, true, 0.05);
  with_forces.initial_positions = s.initial_positions;
  with_forces.has_forces = true;
  with_forces.route = "hybrid";
  const AnalysisResult relaxed = analyze(with_forces, hull_options());
  ASSERT_GT(relaxed.gz.x_at_max, 0.95 * relaxed.options.gz_x_window);
  EXPECT_FALSE(has_warning(relaxed, "typical of raw"));
}

}  // namespace
}  // namespace packrelax::analysis
