// HeapRetention (model/heap_retention.hpp): while alive, a freed large block stays in the heap for
// the next allocation (no munmap, no page faults); after the last one ends the heap is trimmed.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>

#include "model/heap_retention.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace packrelax {
namespace {

constexpr std::size_t kBlock = std::size_t{64} << 20;  // above glibc's largest mmap threshold (32 MiB)

TEST(HeapRetention, NestsAndCountsItsScopes) {
  const int base = HeapRetention::depth();
  {
    const HeapRetention outer;
    EXPECT_EQ(HeapRetention::depth(), base + 1);
    {
      const HeapRetention inner;
      EXPECT_EQ(HeapRetention::depth(), base + 2);
    }
    EXPECT_EQ(HeapRetention::depth(), base + 1);
  }
  EXPECT_EQ(HeapRetention::depth(), base);
}

#if defined(__GLIBC__)
// What glibc holds: mmapped blocks in use (hblkhd) and free bytes kept in the main heap (fordblks).
TEST(HeapRetention, KeepsALargeFreedBlockInTheHeapUntilItEnds) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer replaces glibc's malloc: mallinfo2() reads zeros and mallopt() does not "
                  "act, so glibc's heap cannot be observed in this build";
#endif
  ASSERT_EQ(HeapRetention::depth(), 0);
  const std::size_t free0 = mallinfo2().fordblks;  // free bytes the heap already held
  {
    // glibc's default: a 64 MiB block is mmapped and unmapped again when freed.
    void* p = std::malloc(kBlock);
    ASSERT_NE(p, nullptr);
    std::memset(p, 1, kBlock);
    EXPECT_GE(mallinfo2().hblkhd, kBlock);
    std::free(p);
    EXPECT_LT(mallinfo2().hblkhd, kBlock);
    EXPECT_LT(mallinfo2().fordblks, free0 + kBlock);
  }
  {
    const HeapRetention keep;
    void* p = std::malloc(kBlock);
    ASSERT_NE(p, nullptr);
    std::memset(p, 1, kBlock);
    EXPECT_LT(mallinfo2().hblkhd, kBlock) << "the block must come from the heap, not from mmap";
    std::free(p);
    EXPECT_GE(mallinfo2().fordblks, free0 + kBlock) << "the freed block must stay in the heap";
    void* q = std::malloc(kBlock);  // reuses it
    ASSERT_NE(q, nullptr);
    EXPECT_LT(mallinfo2().fordblks, free0 + kBlock);
    std::free(q);
  }
  EXPECT_LT(mallinfo2().fordblks, free0 + kBlock) << "the heap is trimmed when the last retention ends";
  // And the defaults are back: large blocks are mmapped again.
  void* p = std::malloc(kBlock);
  ASSERT_NE(p, nullptr);
  EXPECT_GE(mallinfo2().hblkhd, kBlock);
  std::free(p);
}
#endif

}  // namespace
}  // namespace packrelax
