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
    // glibc's documented defaults (mallopt(3)). Setting them also ends glibc's dynamic adjustment
    // of the mmap threshold: it stays at the value it had reached (128 KiB to 32 MiB), which only
    // decides whether blocks below 32 MiB come from mmap or from the heap.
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
