#pragma once
// JSON files (nlohmann::json): written atomically, read with errors naming the file.
#include <filesystem>

#include <nlohmann/json.hpp>

namespace packrelax {

// Pretty-printed with `indent` spaces and a final newline, through write_file_atomically.
void write_json(const std::filesystem::path& path, const nlohmann::json& value, int indent = 2);

// InputError "<file>: ..." if missing or not valid JSON (nlohmann's message gives line/column).
nlohmann::json read_json(const std::filesystem::path& path);

}  // namespace packrelax
