#pragma once
// Raw binary records for checkpoints (DEM state, driver counters). Values are written in the
// machine's own representation: a checkpoint is for resuming on the same build, bit for bit, not
// an exchange format. Reads that run short throw InputError("checkpoint: truncated file").
#include <cstdint>
#include <istream>
#include <ostream>
#include <type_traits>
#include <vector>

#include "model/types.hpp"

namespace packrelax::binary {

template <class T>
void put(std::ostream& o, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  o.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <class T>
void get(std::istream& in, T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  in.read(reinterpret_cast<char*>(&v), sizeof(T));
  if (!in) throw InputError("checkpoint: truncated file");
}

template <class T>
void put_vec(std::ostream& o, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  put(o, n);
  o.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

// `max_n` bounds the stored length, so a corrupt file cannot ask for an absurd allocation.
template <class T>
void get_vec(std::istream& in, std::vector<T>& v, std::uint64_t max_n) {
  std::uint64_t n = 0;
  get(in, n);
  if (n > max_n) throw InputError("checkpoint: corrupt array length");
  v.resize(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw InputError("checkpoint: truncated file");
}

}  // namespace packrelax::binary
