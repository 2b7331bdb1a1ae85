#include "relax/explicit/checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <string>

#include "io/atomic_file.hpp"
#include "io/binary_io.hpp"

namespace packrelax::relax {

namespace {

// Format 03: the run's identity (route, input fingerprint) follows the tag; then the driver state,
// whose stall window (best criteria ratio and its step) follows the energy budget. A file with the
// same prefix and another number is refused with a clear message, not misread.
constexpr char kDriverMagic[8] = {'P', 'R', 'X', 'R', 'E', 'L', '0', '3'};
constexpr char kDriverMagicPrefix[6] = {'P', 'R', 'X', 'R', 'E', 'L'};

using binary::get;
using binary::put;

constexpr std::uint64_t kFnvOffset = 14695981039346656037ull, kFnvPrime = 1099511628211ull;

template <class T>
void fnv1a(std::uint64_t& h, const T& value) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  for (const unsigned char b : bytes) h = (h ^ b) * kFnvPrime;
}

constexpr std::uint64_t kMaxRouteName = 64;

void put_identity(std::ostream& o, const CheckpointIdentity& id) {
  put(o, static_cast<std::uint64_t>(id.route.size()));
  o.write(id.route.data(), static_cast<std::streamsize>(id.route.size()));
  put(o, id.n_spheres);
  put(o, id.n_mobile);
  put(o, id.input_hash);
  put(o, id.mobility_hash);
}

CheckpointIdentity get_identity(std::istream& in) {
  CheckpointIdentity id;
  std::uint64_t len = 0;
  get(in, len);
  if (!in || len > kMaxRouteName) throw InputError("checkpoint: corrupt route name");
  id.route.resize(len);
  in.read(id.route.data(), static_cast<std::streamsize>(len));
  get(in, id.n_spheres);
  get(in, id.n_mobile);
  get(in, id.input_hash);
  get(in, id.mobility_hash);
  if (!in) throw InputError("checkpoint: truncated identity");
  return id;
}

}  // namespace

CheckpointIdentity checkpoint_identity(const dem::DemSystem& sys, const std::string& route) {
  CheckpointIdentity id;
  id.route = route;
  id.n_spheres = sys.size();
  id.n_mobile = sys.n_mobile();
  id.input_hash = id.mobility_hash = kFnvOffset;
  for (std::size_t i = 0; i < sys.size(); ++i) {
    const Vec3 x = sys.initial_position(i);
    fnv1a(id.input_hash, sys.id(i));
    for (int k = 0; k < 3; ++k) fnv1a(id.input_hash, x[k]);
    fnv1a(id.input_hash, sys.radius(i));
    fnv1a(id.mobility_hash, static_cast<std::uint8_t>(sys.is_fixed(i)));
  }
  return id;
}

std::string CheckpointIdentity::differences(const CheckpointIdentity& c) const {
  std::string d;
  auto add = [&](const std::string& what) { d += (d.empty() ? "" : "; ") + what; };
  if (route != c.route) add("route: " + route + " here, " + c.route + " in the checkpoint");
  if (n_spheres != c.n_spheres || n_mobile != c.n_mobile)
    add("spheres: " + std::to_string(n_spheres) + " (" + std::to_string(n_mobile) + " mobile) here, " +
        std::to_string(c.n_spheres) + " (" + std::to_string(c.n_mobile) + " mobile) in the checkpoint");
  else if (mobility_hash != c.mobility_hash)
    add("the mobile/fixed selection differs (another region option?)");
  if (n_spheres == c.n_spheres && input_hash != c.input_hash)
    add("the input positions, ids or radii differ (another input file, length unit or diameter?)");
  return d;
}

void save_checkpoint(const std::filesystem::path& path, const dem::DemSystem& sys, const DriverState& d,
                     const std::string& route) {
  const CheckpointIdentity id = checkpoint_identity(sys, route);
  write_file_atomically(path, [&](std::ostream& o) {
    o.write(kDriverMagic, sizeof kDriverMagic);
    put_identity(o, id);
    put(o, d.events);
    put(o, d.z0);
    put(o, d.e_avail);
    put(o, d.best_criteria_ratio);
    put(o, d.best_step);
    put(o, d.balanced_since);
    put(o, static_cast<std::uint64_t>(d.traces.size()));
    o.write(reinterpret_cast<const char*>(d.traces.data()), static_cast<std::streamsize>(d.traces.size() * sizeof(TraceRow)));
    sys.save(o);
  });
}

void load_checkpoint(const std::filesystem::path& path, dem::DemSystem& sys, DriverState& d, const std::string& route) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open checkpoint '" + path.string() + "'");
  char magic[8];
  in.read(magic, sizeof magic);
  if (in && std::string(magic, 6) == std::string(kDriverMagicPrefix, 6) && std::string(magic, 8) != std::string(kDriverMagic, 8))
    throw InputError("'" + path.string() + "' is a checkpoint of an older packrelax (format " + std::string(magic + 6, 2) +
                     ", this one reads " + std::string(kDriverMagic + 6, 2) + "): start the run afresh");
  if (!in || std::string(magic, 8) != std::string(kDriverMagic, 8))
    throw InputError("'" + path.string() + "' is not a packrelax explicit-route checkpoint");
  const std::string differs = checkpoint_identity(sys, route).differences(get_identity(in));
  if (!differs.empty())
    throw InputError("'" + path.string() + "' is the checkpoint of another run (" + differs +
                     "): resume with the route and input of the run that wrote it, or start afresh");
  get(in, d.events);
  get(in, d.z0);
  get(in, d.e_avail);
  get(in, d.best_criteria_ratio);
  get(in, d.best_step);
  get(in, d.balanced_since);
  std::uint64_t nt = 0;
  get(in, nt);
  if (nt > (std::uint64_t(1) << 32)) throw InputError("checkpoint: corrupt trace count");
  d.traces.resize(nt);
  in.read(reinterpret_cast<char*>(d.traces.data()), static_cast<std::streamsize>(nt * sizeof(TraceRow)));
  if (!in) throw InputError("checkpoint: truncated traces");
  try {
    sys.load(in);
  } catch (const InputError& e) {
    throw InputError("'" + path.string() + "': " + e.what());
  }
}

}  // namespace packrelax::relax
