// Stage 2 (Ipopt friction-constrained forces) on the state of a finished run, side by side for
// several KKT orderings and starts: the same problem the implicit and hybrid routes solve after
// stage 1 (implicit::friction_problem_at: the run's geometry and contacts; its stage-1 forces are
// the warm start).
//
// Usage: bench_friction RUN_DIR [--orderings amd,scotch,...] [--starts auto,cold,warm]
//                       [--curvatures convex,exact] [--max-seconds S] [--repeat K] [--progress-every S]
//                       [--describe I,J,...] [--hold I,J,...] [--print-level K]
//   RUN_DIR is a `packrelax relax` output directory (summary.json, spheres.csv, contacts.csv).
// Prints one row per (ordering, start): Ipopt status, iterations, wall seconds, seconds per
// iteration, sliding contacts, mean normal force, and how far its network is from the first row's
// (max |Δf| / F0 over the contacts: every row solves the same strictly convex program).
// --curvatures convex,exact compares the cone rows' Hessian treatments (friction/contact_terms.hpp);
// the H(l>0) column counts the Hessians at which some cone multiplier estimate was positive.
// --repeat K solves each combination K times in the process and reports whether the iterations
// and forces repeat exactly. --progress-every S prints Ipopt's progress line (iteration,
// infeasibilities, barrier parameter, rate) to stderr every S seconds of a solve.
// Diagnosis: --describe I,... prints each listed sphere's contacts (partner and whether it is
// balanced, normal, stage-1 force as f_n / F0 and mobilisation |f_t| / (μ f_n)) and the rank of its
// balance rows; --hold I,... removes the listed mobile spheres from the balanced set (their rows
// are dropped, they react like fixed spheres) to see whether one sphere is what a solve trips on.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "friction/friction.hpp"
#include "io/state_io.hpp"
#include "relax/implicit/implicit.hpp"

using namespace packrelax;

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// Each listed sphere's contacts at the state and the rank of its 6 balance rows (scaled as the
// solve scales them: forces by F0 = its weight, torques by F0 d).
void describe_spheres(const friction::FrictionProblem& fp, const std::vector<Index>& which) {
  for (const Index i : which) {
    if (i < 0 || static_cast<std::size_t>(i) >= fp.centres.size()) throw InputError("--describe: no sphere " + std::to_string(i));
    const double F0 = fp.external_force[i].norm() > 0 ? fp.external_force[i].norm() : 1.0;
    const double L0 = fp.length_scale;
    std::vector<std::size_t> mine;
    for (std::size_t c = 0; c < fp.contacts.size(); ++c)
      if (fp.contacts[c].i == i || fp.contacts[c].j == i) mine.push_back(c);
    std::printf("sphere %lld (%s): %zu contacts, weight %.4e N\n", static_cast<long long>(i),
                fp.balance[i] == friction::BalanceMode::Fixed ? "not balanced" : "balanced", mine.size(), F0);
    Eigen::MatrixXd A(6, 3 * mine.size());
    Vec3 net = fp.external_force[i];
    for (std::size_t k = 0; k < mine.size(); ++k) {
      const auto& c = fp.contacts[mine[k]];
      const double sign = c.i == i ? 1.0 : -1.0;  // the force on i is sign × the contact's force
      const Index partner = c.i == i ? c.j : c.i;
      const Vec3 n = sign * c.normal;             // from the partner to i
      Vec3 f = Vec3::Zero();
      if (mine[k] < fp.initial_forces.size()) f = sign * fp.initial_forces[mine[k]];
      net += f;
      const double fn = f.dot(n), ft = (f - fn * n).norm();
      const Vec3 lever = c.point - fp.centres[i];
      std::printf("  contact %zu: partner %lld (%s), n (%+.4f %+.4f %+.4f), stage-1 f_n %.4e F0, mobilisation %.6f, mu %.3g\n",
                  mine[k], static_cast<long long>(partner),
                  fp.balance[partner] == friction::BalanceMode::Fixed ? "fixed" : "balanced", n.x(), n.y(), n.z(), fn / F0,
                  c.friction * fn > 0 ? ft / (c.friction * fn) : 0.0, c.friction);
      for (int a = 0; a < 3; ++a) {
        Vec3 e = Vec3::Zero();
        e[a] = 1.0;
        A.block<3, 1>(0, 3 * k + a) = e;
        A.block<3, 1>(3, 3 * k + a) = lever.cross(e) / L0;
      }
    }
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
    std::printf("  balance rows: singular values");
    for (Eigen::Index k = 0; k < svd.singularValues().size(); ++k) std::printf(" %.3e", svd.singularValues()[k]);
    std::printf("; stage-1 net force %.3e F0\n", net.norm() / F0);
  }
}

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_friction RUN_DIR [--orderings amd,scotch] [--starts auto,cold,warm] "
                         "[--max-seconds S] [--repeat K] [--progress-every S] [--curvatures convex,exact] [--describe I,..] [--hold I,..] [--print-level K]\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::vector<std::string> orderings{"amd", "scotch"}, starts{"auto"};
  double max_seconds = 600;
  int repeat = 1;
  double progress_every = 0;  // 0: no progress lines
  std::vector<Index> describe, hold;
  std::vector<std::string> curvatures{"convex"};
  int print_level = 0;  // Ipopt's own iteration log (5: one line per iteration, with lg(rg), alpha)
  auto indices = [](const std::string& v) {
    std::vector<Index> out;
    for (const auto& t : split(v)) out.push_back(static_cast<Index>(std::stoll(t)));
    return out;
  };
  for (int a = 2; a < argc; ++a) {
    const std::string s = argv[a];
    if (a + 1 >= argc) throw InputError(s + " needs a value");
    const std::string v = argv[++a];
    if (s == "--orderings") orderings = split(v);
    else if (s == "--starts") starts = split(v);
    else if (s == "--max-seconds") max_seconds = std::stod(v);
    else if (s == "--repeat") repeat = std::stoi(v);
    else if (s == "--progress-every") progress_every = std::stod(v);
    else if (s == "--describe") describe = indices(v);
    else if (s == "--hold") hold = indices(v);
    else if (s == "--print-level") print_level = std::stoi(v);
    else if (s == "--curvatures") curvatures = split(v);
    else throw InputError("unknown option " + s);
  }
  const std::map<std::string, friction::KktOrdering> ordering_of{
      {"amd", friction::KktOrdering::Amd},   {"amf", friction::KktOrdering::Amf},   {"scotch", friction::KktOrdering::Scotch},
      {"pord", friction::KktOrdering::Pord}, {"qamd", friction::KktOrdering::Qamd}, {"automatic", friction::KktOrdering::Automatic}};
  const std::map<std::string, friction::ConeCurvature> curvature_of{{"convex", friction::ConeCurvature::Convex},
                                                                    {"exact", friction::ConeCurvature::Exact}};
  const std::map<std::string, friction::WarmStart> start_of{
      {"auto", friction::WarmStart::Auto}, {"cold", friction::WarmStart::None}, {"warm", friction::WarmStart::Primal}};

  const StaticState st = read_state(dir);
  friction::FrictionProblem fp = implicit::friction_problem_at(st);
  for (const Index i : hold) {
    if (i < 0 || static_cast<std::size_t>(i) >= fp.balance.size()) throw InputError("--hold: no sphere " + std::to_string(i));
    fp.balance[i] = friction::BalanceMode::Fixed;
  }
  if (!hold.empty()) std::printf("held (not balanced): %zu spheres\n", hold.size());
  describe_spheres(fp, describe);
  std::size_t n_mobile = 0;
  for (const auto m : st.mobility) n_mobile += m == Mobility::Mobile;
  std::printf("%s: %zu spheres, %zu mobile, %zu contacts, mu %.3g\n", dir.c_str(), st.size(), n_mobile,
              fp.contacts.size(), st.material.friction);
  std::printf("%-8s %-5s %-6s %-22s %5s %9s %8s %8s %12s %10s %7s %s\n", "ordering", "start", "cones", "status", "its",
              "wall[s]", "s/it", "sliding", "<f_n>[N]", "max|df|/F0", "H(l>0)", "repeats");
  std::vector<friction::ContactForceResult> first;
  for (const auto& on : orderings) {
    if (!ordering_of.count(on)) throw InputError("unknown ordering " + on);
    for (const auto& sn : starts)
    for (const auto& cn : curvatures) {
      if (!start_of.count(sn)) throw InputError("unknown start " + sn);
      if (!curvature_of.count(cn)) throw InputError("unknown cone curvature " + cn);
      friction::FrictionOptions o;
      o.cone_curvature = curvature_of.at(cn);
      o.ordering = ordering_of.at(on);
      o.warm_start = start_of.at(sn);
      o.max_seconds = max_seconds;
      o.diagnose_infeasibility = false;  // a timing run: no diagnosis solves after a failure
      o.print_level = print_level;
      if (progress_every > 0) {
        o.progress = &std::cerr;
        o.progress_every_seconds = progress_every;
      }
      friction::FrictionResult r;
      std::string repeats = "-";
      for (int k = 0; k < repeat; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        friction::FrictionResult rk = friction::solve_friction(fp, o);
        rk.summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (k > 0) {
          bool same = rk.summary.iterations == r.summary.iterations && rk.forces.size() == r.forces.size();
          for (std::size_t c = 0; same && c < rk.forces.size(); ++c)
            same = rk.forces[c].normal == r.forces[c].normal && rk.forces[c].tangential == r.forces[c].tangential;
          repeats = (repeats == "-" || repeats == "yes") && same ? "yes" : "NO";
        } else {
          r = std::move(rk);
        }
      }
      const auto& s = r.summary;
      double fn = 0, diff = 0;
      for (const auto& c : r.forces) fn += c.normal;
      if (r.ok() && first.empty()) first = r.forces;
      if (r.ok() && first.size() == r.forces.size())
        for (std::size_t c = 0; c < first.size(); ++c)
          diff = std::max({diff, std::abs(first[c].normal - r.forces[c].normal) / s.force_scale,
                           (first[c].tangential - r.forces[c].tangential).norm() / s.force_scale});
      const std::string status = std::string(friction::to_string(s.status)) + (s.warm_started ? " (warm)" : " (cold)") +
                                 (s.attempts > 1 ? " x" + std::to_string(s.attempts) : "");
      int its = 0;  // over every attempt (a failed start and its fallback)
      int positive = 0;  // Hessians at which some cone multiplier estimate was > 0
      for (const auto& at : s.attempt_log) {
        its += at.iterations;
        positive += at.positive_multiplier_hessians;
      }
      std::printf("%-8s %-5s %-6s %-22s %5d %9.2f %8.3f %8zu %12.6e %10.2e %7d %s\n", on.c_str(), sn.c_str(), cn.c_str(),
                  status.c_str(), its, s.seconds, its > 0 ? s.seconds / its : 0.0, s.n_sliding,
                  r.forces.empty() ? 0.0 : fn / static_cast<double>(r.forces.size()), r.ok() ? diff : NAN, positive,
                  repeats.c_str());
      if (s.dependent_rows > 0) {
        std::printf("  (%zu dependent balance rows dropped, on spheres", s.dependent_rows);
        for (const Index i : s.reduced_spheres) std::printf(" %lld", static_cast<long long>(i));
        std::printf(")\n");
      }
      std::fflush(stdout);
    }
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_friction: %s\n", e.what());
  return 2;
}
