#include "relax/explicit/checkpoint.hpp"

#include <fstream>
#include <string>

#include "io/atomic_file.hpp"
#include "io/binary_io.hpp"

namespace packrelax::relax {

namespace {

// Format 02: the stall window (best criteria ratio and its step) follows the energy budget. A file
// with the same prefix and another number is refused with a clear message, not misread.
constexpr char kDriverMagic[8] = {'P', 'R', 'X', 'R', 'E', 'L', '0', '2'};
constexpr char kDriverMagicPrefix[6] = {'P', 'R', 'X', 'R', 'E', 'L'};

using binary::get;
using binary::put;

}  // namespace

void save_checkpoint(const std::filesystem::path& path, const dem::DemSystem& sys, const DriverState& d) {
  write_file_atomically(path, [&](std::ostream& o) {
    o.write(kDriverMagic, sizeof kDriverMagic);
    put(o, d.events);
    put(o, d.z0);
    put(o, d.e_avail);
    put(o, d.best_criteria_ratio);
    put(o, d.best_step);
    put(o, static_cast<std::uint64_t>(d.traces.size()));
    o.write(reinterpret_cast<const char*>(d.traces.data()), static_cast<std::streamsize>(d.traces.size() * sizeof(TraceRow)));
    sys.save(o);
  });
}

void load_checkpoint(const std::filesystem::path& path, dem::DemSystem& sys, DriverState& d) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open checkpoint '" + path.string() + "'");
  char magic[8];
  in.read(magic, sizeof magic);
  if (in && std::string(magic, 6) == std::string(kDriverMagicPrefix, 6) && std::string(magic, 8) != std::string(kDriverMagic, 8))
    throw InputError("'" + path.string() + "' is a checkpoint of an older packrelax (format " + std::string(magic + 6, 2) +
                     ", this one reads " + std::string(kDriverMagic + 6, 2) + "): start the run afresh");
  if (!in || std::string(magic, 8) != std::string(kDriverMagic, 8))
    throw InputError("'" + path.string() + "' is not a packrelax explicit-route checkpoint");
  get(in, d.events);
  get(in, d.z0);
  get(in, d.e_avail);
  get(in, d.best_criteria_ratio);
  get(in, d.best_step);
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
