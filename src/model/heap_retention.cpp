#include "model/heap_retention.hpp"

#include <climits>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace packrelax {
namespace {
std::mutex& retention_mutex() {
  static std::mutex m;
  return m;
}
int retention_depth = 0;  // guarded by retention_mutex()
}  // namespace

HeapRetention::HeapRetention() {
  std::lock_guard<std::mutex> lock(retention_mutex());
  if (retention_depth++ == 0) {
#if defined(__GLIBC__)
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
#endif
  }
}

HeapRetention::~HeapRetention() {
  std::lock_guard<std::mutex> lock(retention_mutex());
  if (--retention_depth == 0) {
#if defined(__GLIBC__)
    // glibc's documented defaults (mallopt(3)); setting them also keeps the mmap threshold fixed at
    // 128 KiB from here on instead of glibc's dynamic one: a larger threshold only ever moved
    // allocations of up to 32 MiB into the heap, which is what this class does on purpose anyway.
    mallopt(M_MMAP_MAX, 65536);
    mallopt(M_TRIM_THRESHOLD, 128 * 1024);
    malloc_trim(0);
#endif
  }
}

int HeapRetention::depth() {
  std::lock_guard<std::mutex> lock(retention_mutex());
  return retention_depth;
}

}  // namespace packrelax
