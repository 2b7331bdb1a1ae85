// Explicit-route throughput, side by side with LIGGGHTS 3.8.
//
// Workload: the shipped PackingGeneration sample (data/pg_10000_periodic.txt, 10 000 spheres,
// treated as a box) or any `x y z` / `id x y z` text file of centres in units of d, scaled to
// d = 1.59 mm; every sphere whose centre is less than SHELL (default 4) diameters from a face of the
// centres' bounding box is fixed (`--cylinder`: from the lateral wall r = max r or the floor/top,
// for the shipped Voro++ cylinder). Acrylic (E = 3.2 GPa, ν = 0.3, ρ = 1150, μ = 0.28),
// dt = 0.15 T_R, gravity on, every velocity zero at the start (the samples have no overlaps:
// a near-static start).
//
// One run measures, interleaved and repeated K times (best of K reported, median too):
//   packrelax dem::DemSystem on each requested thread count (default 1 and 2), N steps from the
//   initial state (the timed region is DemSystem::step(N), set-up excluded), and
//   LIGGGHTS on 1 process via benchmarks/liggghts/run_liggghts.py, N steps, on the SAME spheres
//   (a bed CSV `id,x,y,z,fixed` is written from this program's selection; LIGGGHTS's "Loop time"
//   is the timed region, set-up excluded).
// It prints a table of mobile-sphere steps per second with the ratios to LIGGGHTS and the
// thread speed-up. The machine load average (/proc/loadavg) is printed before and after.
//
// Usage: bench_explicit [FILE] [--steps N] [--repeat K] [--threads 1,2] [--shell S] [--cylinder]
//                       [--no-liggghts] [--workdir DIR] [--python python3]
// The default FILE and the LIGGGHTS script are found from the source tree (compile-time path,
// then $PACKRELAX_SOURCE_DIR, then the CMakeCache.txt above the executable, then the parents of the
// working directory), so the program runs from any directory.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "explicit/dem.hpp"

using namespace packrelax;
namespace fs = std::filesystem;

namespace {

constexpr const char* kSample = "data/pg_10000_periodic.txt";
constexpr const char* kScript = "benchmarks/liggghts/run_liggghts.py";

bool is_source_root(const fs::path& p) {
  std::error_code ec;
  return fs::exists(p / kSample, ec) && fs::exists(p / kScript, ec);
}

// The packrelax source tree, wherever the program is run from.
fs::path source_root() {
  std::error_code ec;
  const fs::path here = fs::path(__FILE__);
  if (here.is_absolute() && is_source_root(here.parent_path().parent_path())) return here.parent_path().parent_path();
  if (const char* env = std::getenv("PACKRELAX_SOURCE_DIR"); env && is_source_root(env)) return env;
  // The build tree's CMakeCache.txt names the source directory.
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  for (fs::path d = ec ? fs::path() : exe.parent_path(); !d.empty(); d = d.parent_path()) {
    std::ifstream cache(d / "CMakeCache.txt");
    std::string line;
    while (cache && std::getline(cache, line)) {
      const std::string key = "CMAKE_HOME_DIRECTORY:INTERNAL=";
      if (line.rfind(key, 0) == 0 && is_source_root(line.substr(key.size()))) return line.substr(key.size());
    }
    if (d == d.parent_path()) break;
  }
  for (fs::path d = fs::current_path(ec); !d.empty(); d = d.parent_path()) {
    if (is_source_root(d)) return d;
    if (d == d.parent_path()) break;
  }
  return {};
}

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

struct Bed {
  Packing packing;
  std::string what;
};

Bed make_bed(const std::string& file, double d, double shell, bool cylinder) {
  std::ifstream in(file);
  if (!in) throw InputError("cannot open " + file);
  Bed bed;
  Packing& p = bed.packing;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::vector<double> c;
    for (double v; ls >> v;) c.push_back(v);
    if (c.size() < 3) continue;
    // `x y z [d]` (PackingGeneration) or `id x y z` (Voro++: 4 columns with an integer first one)
    const bool id_first = c.size() == 4 && cylinder;
    const double* q = c.data() + (id_first ? 1 : 0);
    p.centres.emplace_back(q[0] * d, q[1] * d, q[2] * d);
  }
  if (p.centres.empty()) throw InputError("no sphere in " + file);
  Vec3 lo = p.centres[0], hi = p.centres[0];
  for (const Vec3& c : p.centres) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  double rmax = 0;
  for (const Vec3& c : p.centres) rmax = std::max(rmax, std::hypot(c.x(), c.y()));
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3& c = p.centres[i];
    double inner;
    if (cylinder)  // lateral wall (the outermost centres) and the floor/top of the bed
      inner = std::min({rmax - std::hypot(c.x(), c.y()), c.z() - lo.z(), hi.z() - c.z()});
    else  // the six faces of the centres' bounding box
      inner = std::min((c - lo).minCoeff(), (hi - c).minCoeff());
    p.mobility.push_back(inner >= shell * d ? Mobility::Mobile : Mobility::Fixed);
    p.ids.push_back(static_cast<std::int64_t>(i + 1));
  }
  p.nominal_diameter = d;
  p.source = file;
  bed.what = cylinder ? "cylinder (shell from the lateral wall, floor and top)" : "box (shell from the bounding-box faces)";
  return bed;
}

void write_bed_csv(const Packing& p, const fs::path& out) {
  std::ofstream o(out);
  o << "id,x,y,z,fixed\n";
  char buf[160];
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%lld,%.17g,%.17g,%.17g,%d\n", static_cast<long long>(p.ids[i]), p.centres[i].x(),
                  p.centres[i].y(), p.centres[i].z(), p.is_fixed(i) ? 1 : 0);
    o << buf;
  }
  if (!o) throw InputError("cannot write " + out.string());
}

// Crude extraction of a number after "key": in a one-line JSON object.
double json_number(const std::string& j, const std::string& key) {
  const auto at = j.find("\"" + key + "\":");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(j.c_str() + at + key.size() + 3, nullptr);
}

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Sample {
  double wall = 0;  // timed region [s]
  double cpu = 0;   // process CPU time in it [s] (all threads)
  std::size_t pairs = 0;
  long long contacts = 0;
  std::int64_t rebuilds = 0;
};

Sample run_packrelax(const Packing& p, const Material& m, int threads, long steps) {
  dem::IntegratorOptions o;
  o.threads = threads;
  dem::DemSystem s(p, m, o);
  const double c0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  s.step(steps);
  Sample r;
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu = cpu_seconds() - c0;
  r.pairs = s.n_listed_pairs();
  r.contacts = static_cast<long long>(s.residuals().n_contacts);
  r.rebuilds = s.rebuilds() - 1;  // the initial build is set-up
  return r;
}

struct LgSample {
  bool ok = false;
  double loop = 0;
  double pairs = 0, contacts = 0, builds = 0;
  std::string code = "LIGGGHTS";
};

LgSample run_liggghts(const std::string& python, const fs::path& script, const fs::path& csv, const fs::path& workdir,
                      long steps, const Material& m, double d) {
  char cmd[4096];
  std::snprintf(cmd, sizeof cmd,
                "'%s' '%s' '%s' --diameter %.17g --youngs %.17g --poisson %.17g --density %.17g --friction %.17g "
                "--steps %ld --repeat 1 --threads 1 --workdir '%s' 2>>'%s'",
                python.c_str(), script.c_str(), csv.c_str(), d, m.youngs_modulus, m.poisson_ratio, m.density, m.friction,
                steps, workdir.c_str(), (workdir / "run_liggghts.stderr").c_str());
  LgSample r;
  std::error_code ec;
  fs::create_directories(workdir, ec);
  FILE* pipe = popen(cmd, "r");
  if (!pipe) return r;
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe)) out += buf;
  const int status = pclose(pipe);
  if (status != 0) return r;
  // The JSON object is the last line of stdout.
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  const auto nl = out.find_last_of('\n');
  const std::string j = nl == std::string::npos ? out : out.substr(nl + 1);
  if (j.empty() || j[0] != '{') return r;
  r.loop = json_number(j, "loop_time_s");
  r.pairs = json_number(j, "pairs_per_step");
  r.contacts = json_number(j, "contacts_end");
  r.builds = json_number(j, "neighbor_list_builds");
  if (const auto c = j.find("\"code\": \""); c != std::string::npos)
    r.code = j.substr(c + 9, j.find('"', c + 9) - c - 9);
  r.ok = r.loop > 0;
  return r;
}

double best(const std::vector<double>& v) { return v.empty() ? std::nan("") : *std::min_element(v.begin(), v.end()); }
double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) try {
  const fs::path root = source_root();
  std::string file;
  long steps = 20000;
  int repeat = 3;
  std::vector<int> threads;
  double shell = 4.0;
  bool cylinder = false, liggghts = true;
  fs::path workdir = fs::temp_directory_path() / ("packrelax_bench_explicit." + std::to_string(getpid()));
  std::string python = "python3";
  for (int a = 1; a < argc; ++a) {
    const std::string s = argv[a];
    auto next = [&]() -> std::string {
      if (a + 1 >= argc) throw InputError("missing value after " + s);
      return argv[++a];
    };
    if (s == "--steps") steps = std::atol(next().c_str());
    else if (s == "--repeat") repeat = std::atoi(next().c_str());
    else if (s == "--threads") {
      std::stringstream ss(next());
      for (std::string t; std::getline(ss, t, ',');) threads.push_back(std::atoi(t.c_str()));
    } else if (s == "--shell") shell = std::atof(next().c_str());
    else if (s == "--cylinder") cylinder = true;
    else if (s == "--no-liggghts") liggghts = false;
    else if (s == "--workdir") workdir = next();
    else if (s == "--python") python = next();
    else if (s == "-h" || s == "--help") {
      std::printf("usage: %s [FILE] [--steps N] [--repeat K] [--threads 1,2] [--shell S] [--cylinder] [--no-liggghts] "
                  "[--workdir DIR] [--python python3]\n", argv[0]);
      return 0;
    } else if (!s.empty() && s[0] != '-' && file.empty()) file = s;
    else throw InputError("unknown argument " + s);
  }
  if (threads.empty()) threads = {1, 2};
  if (steps <= 0 || repeat <= 0) throw InputError("--steps and --repeat must be > 0");
  if (file.empty()) {
    if (root.empty()) throw InputError("cannot find the packrelax source tree for the default sample; give FILE or set PACKRELAX_SOURCE_DIR");
    file = (root / (cylinder ? "data/voropp_pack_cylinder.txt" : kSample)).string();
  }
  const double d = 1.59e-3;
  const Bed bed = make_bed(file, d, shell, cylinder);
  const Packing& p = bed.packing;
  const Material m = Material::preset("acrylic");
  const fs::path script = root.empty() ? fs::path() : root / kScript;
  if (liggghts && (script.empty() || !fs::exists(script))) {
    std::fprintf(stderr, "bench_explicit: run_liggghts.py not found; LIGGGHTS skipped\n");
    liggghts = false;
  }
  fs::create_directories(workdir);
  const fs::path csv = workdir / "bed.csv";
  if (liggghts) write_bed_csv(p, csv);

  {
    dem::IntegratorOptions o;
    dem::DemSystem s(p, m, o);
    std::printf("bed: %s\n  %s, %zu spheres, %zu mobile, %zu fixed (%.3g d shell), d = %.3g m\n", bed.what.c_str(),
                file.c_str(), p.size(), p.count_mobile(), p.count_fixed(), shell, d);
    std::printf("  acrylic E = %.3g Pa, nu = %.2f, rho = %.0f kg/m3, mu = %.2f; dt = %.4e s = %.3f T_R (T_R = %.4e s); "
                "%zu listed pairs at the start (fixed-fixed excluded); %ld steps per run, best of %d, interleaved\n",
                m.youngs_modulus, m.poisson_ratio, m.density, m.friction, s.dt(), s.dt() / s.rayleigh_time(),
                s.rayleigh_time(), s.n_listed_pairs(), steps, repeat);
  }
  std::printf("load average before: %s (%ld cores online)\n", loadavg().c_str(), sysconf(_SC_NPROCESSORS_ONLN));
  std::fflush(stdout);

  std::vector<std::vector<double>> walls(threads.size());
  std::vector<Sample> last(threads.size());
  std::vector<double> lg_loops;
  LgSample lg_last;
  for (int rep = 0; rep < repeat; ++rep) {
    for (std::size_t k = 0; k < threads.size(); ++k) {
      last[k] = run_packrelax(p, m, threads[k], steps);
      walls[k].push_back(last[k].wall);
      std::fprintf(stderr, "  rep %d: packrelax %d thread(s): %.3f s wall, %.3f s CPU\n", rep + 1, threads[k], last[k].wall,
                   last[k].cpu);
    }
    if (liggghts) {
      const LgSample r = run_liggghts(python, script, csv, workdir / "liggghts", steps, m, d);
      if (!r.ok) {
        std::fprintf(stderr, "bench_explicit: LIGGGHTS failed (see %s); skipped\n", (workdir / "liggghts").c_str());
        liggghts = false;
      } else {
        lg_loops.push_back(r.loop);
        lg_last = r;
        std::fprintf(stderr, "  rep %d: LIGGGHTS 1 process: %.3f s\n", rep + 1, r.loop);
      }
    }
  }

  const double nmob = static_cast<double>(p.count_mobile());
  const double lg_rate = liggghts ? steps * nmob / best(lg_loops) : std::nan("");
  double rate1 = std::nan("");
  for (std::size_t k = 0; k < threads.size(); ++k)
    if (threads[k] == 1) rate1 = steps * nmob / best(walls[k]);
  std::printf("\n%-22s %-9s %9s %9s %12s %12s %15s %10s %9s\n", "code", "threads", "best [s]", "median", "pairs(end)",
              "contacts", "mob-sph step/s", "vs LIGGGHTS", "speed-up");
  for (std::size_t k = 0; k < threads.size(); ++k) {
    const double rate = steps * nmob / best(walls[k]);
    char tt[32];
    std::snprintf(tt, sizeof tt, "%d", threads[k]);
    std::printf("%-22s %-9s %9.3f %9.3f %12zu %12lld %15.3e %10s %9s\n", "packrelax (OpenMP)", tt, best(walls[k]),
                median(walls[k]), last[k].pairs, last[k].contacts, rate,
                liggghts ? (std::to_string(rate / lg_rate).substr(0, 5) + "x").c_str() : "-",
                std::isfinite(rate1) ? (std::to_string(rate / rate1).substr(0, 5) + "x").c_str() : "-");
  }
  if (liggghts)
    std::printf("%-22s %-9s %9.3f %9.3f %12.0f %12.0f %15.3e %10s %9s\n", lg_last.code.c_str(), "1 proc", best(lg_loops),
                median(lg_loops), lg_last.pairs, lg_last.contacts, lg_rate, "1.000x", "-");
  std::printf("(mobile-sphere steps/s = steps x %zu mobile / best wall; speed-up relative to packrelax on 1 thread;\n"
              " packrelax rebuilt its Verlet list %lld times, LIGGGHTS %.0f times (incl. set-up) over the run)\n",
              p.count_mobile(), static_cast<long long>(last.empty() ? 0 : last[0].rebuilds), liggghts ? lg_last.builds : 0.0);
  std::printf("load average after: %s\n", loadavg().c_str());
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_explicit: %s\n", e.what());
  return 2;
}
