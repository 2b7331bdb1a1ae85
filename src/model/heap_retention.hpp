#pragma once
// Keeps freed memory in the process heap while a sparse-factorisation solver runs.
//
// Why: MUMPS (inside Ipopt) and CHOLMOD/UMFPACK allocate their factor and frontal workspaces afresh
// at every numerical factorisation. glibc serves allocations above its mmap threshold (at most
// 32 MiB) with mmap and returns them with munmap, so every factorisation touches fresh pages that
// the kernel must fault in and zero. Measured on the 10 000-sphere bed's stage 2 (one thread,
// 80 Ipopt iterations, AMD): 68.4 s wall, of which 15.1 s system time, with glibc's defaults;
// 39.0 s wall and 0.2 s system time with mmap off and trimming off for the solve, the same
// iterates. (Lowering Ipopt's mumps_mem_percent from 1000 to 100 does not help: the cost is the
// allocation pattern, not its size.)
//
// While at least one HeapRetention is alive (they nest, process-wide), glibc's M_MMAP_MAX is 0
// (every allocation comes from the heap) and M_TRIM_THRESHOLD is the largest value, so freed
// workspaces are reused by the next factorisation instead of being unmapped. When the last one
// ends, glibc's default limits are restored (M_MMAP_MAX 65536, M_TRIM_THRESHOLD 128 KiB) and the
// heap is trimmed, so the memory goes back to the system after the solve. The peak resident size
// is that of the largest factorisation, as without it. Without glibc this is a no-op.
namespace packrelax {

class HeapRetention {
 public:
  HeapRetention();
  ~HeapRetention();
  HeapRetention(const HeapRetention&) = delete;
  HeapRetention& operator=(const HeapRetention&) = delete;
  // Number of live HeapRetention objects (for tests).
  static int depth();
};

}  // namespace packrelax
