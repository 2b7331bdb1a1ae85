#include "io/json_io.hpp"

#include <fstream>

#include "io/atomic_file.hpp"
#include "model/types.hpp"

namespace packrelax {

void write_json(const std::filesystem::path& path, const nlohmann::json& value, int indent) {
  const std::string text = value.dump(indent);  // may throw (invalid UTF-8) before anything is written
  write_file_atomically(path, [&](std::ostream& out) { out << text << '\n'; });
}

nlohmann::json read_json(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("cannot open '" + path.string() + "': no such file");
  }
  std::ifstream in(path);
  if (!in) throw InputError("cannot open '" + path.string() + "'");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path.string() + ": invalid JSON: " + e.what());
  }
}

}  // namespace packrelax
