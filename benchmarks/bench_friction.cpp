// Stage 2 (Ipopt friction-constrained forces) on the state of a finished run, side by side for
// several KKT orderings and starts: the same problem the implicit and hybrid routes solve after
// stage 1 (implicit::friction_problem_at: the run's geometry and contacts; its stage-1 forces are
// the warm start).
//
// Usage: bench_friction RUN_DIR [--orderings amd,scotch,...] [--starts auto,cold,warm]
//                       [--max-seconds S] [--repeat K] [--progress-every S]
//   RUN_DIR is a `packrelax relax` output directory (summary.json, spheres.csv, contacts.csv).
// Prints one row per (ordering, start): Ipopt status, iterations, wall seconds, seconds per
// iteration, sliding contacts, mean normal force, and how far its network is from the first row's
// (max |Δf| / F0 over the contacts: every row solves the same strictly convex program).
// --repeat K solves each combination K times in the process and reports whether the iterations
// and forces repeat exactly. --progress-every S prints Ipopt's progress line (iteration,
// infeasibilities, barrier parameter, rate) to stderr every S seconds of a solve.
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

#include "friction/friction.hpp"
#include "io/state_io.hpp"
#include "newton/implicit.hpp"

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

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_friction RUN_DIR [--orderings amd,scotch] [--starts auto,cold,warm] "
                         "[--max-seconds S] [--repeat K] [--progress-every S]\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::vector<std::string> orderings{"amd", "scotch"}, starts{"auto"};
  double max_seconds = 600;
  int repeat = 1;
  double progress_every = 0;  // 0: no progress lines
  for (int a = 2; a < argc; ++a) {
    const std::string s = argv[a];
    if (a + 1 >= argc) throw InputError(s + " needs a value");
    const std::string v = argv[++a];
    if (s == "--orderings") orderings = split(v);
    else if (s == "--starts") starts = split(v);
    else if (s == "--max-seconds") max_seconds = std::stod(v);
    else if (s == "--repeat") repeat = std::stoi(v);
    else if (s == "--progress-every") progress_every = std::stod(v);
    else throw InputError("unknown option " + s);
  }
  const std::map<std::string, friction::KktOrdering> ordering_of{
      {"amd", friction::KktOrdering::Amd},   {"amf", friction::KktOrdering::Amf},   {"scotch", friction::KktOrdering::Scotch},
      {"pord", friction::KktOrdering::Pord}, {"qamd", friction::KktOrdering::Qamd}, {"automatic", friction::KktOrdering::Automatic}};
  const std::map<std::string, friction::WarmStart> start_of{
      {"auto", friction::WarmStart::Auto}, {"cold", friction::WarmStart::None}, {"warm", friction::WarmStart::Primal}};

  const StaticState st = read_state(dir);
  const friction::FrictionProblem fp = implicit::friction_problem_at(st);
  std::size_t n_mobile = 0;
  for (const auto m : st.mobility) n_mobile += m == Mobility::Mobile;
  std::printf("%s: %zu spheres, %zu mobile, %zu contacts, mu %.3g\n", dir.c_str(), st.size(), n_mobile,
              fp.contacts.size(), st.material.friction);
  std::printf("%-8s %-5s %-22s %5s %9s %8s %8s %12s %10s %s\n", "ordering", "start", "status", "its", "wall[s]", "s/it",
              "sliding", "<f_n>[N]", "max|df|/F0", "repeats");
  std::vector<friction::ContactForceResult> first;
  for (const auto& on : orderings) {
    if (!ordering_of.count(on)) throw InputError("unknown ordering " + on);
    for (const auto& sn : starts) {
      if (!start_of.count(sn)) throw InputError("unknown start " + sn);
      friction::FrictionOptions o;
      o.ordering = ordering_of.at(on);
      o.warm_start = start_of.at(sn);
      o.max_seconds = max_seconds;
      o.diagnose_infeasibility = false;  // a timing run: no diagnosis solves after a failure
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
      for (const auto& at : s.attempt_log) its += at.iterations;
      std::printf("%-8s %-5s %-22s %5d %9.2f %8.3f %8zu %12.6e %10.2e %s\n", on.c_str(), sn.c_str(), status.c_str(),
                  its, s.seconds, its > 0 ? s.seconds / its : 0.0, s.n_sliding,
                  r.forces.empty() ? 0.0 : fn / static_cast<double>(r.forces.size()), r.ok() ? diff : NAN,
                  repeats.c_str());
      if (s.dependent_rows > 0)
        std::printf("  (%zu dependent balance rows dropped, on %zu spheres)\n", s.dependent_rows, s.reduced_spheres.size());
      std::fflush(stdout);
    }
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_friction: %s\n", e.what());
  return 2;
}
