#include "openmocap/train/cpu_runtime.hpp"

#include <dlfcn.h>
#include <gtest/gtest.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <torch/torch.h>

#include <cstdlib>
#include <cstring>

namespace omc::train {
namespace {

TEST(CpuRuntime, SetsTorchAndOpenBlasThreads) {
  const CpuRuntime r = configure_cpu_runtime({.threads = 1, .tune_heap = false});
  EXPECT_EQ(r.threads, 1);
  EXPECT_EQ(torch::get_num_threads(), 1);
  using GetThreads = int (*)();
  if (auto get = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"))) {
    EXPECT_EQ(get(), 1);
  }
  EXPECT_NE(describe(r).find("1 thread"), std::string::npos) << describe(r);
}

TEST(CpuRuntime, NamesTheBlasThatSgemmResolvesTo) {
  // libtorch is loaded in this process, and it needs a BLAS.
  const std::string lib = blas_library();
  ASSERT_FALSE(lib.empty());
  const CpuRuntime r = configure_cpu_runtime({.tune_heap = false});
  EXPECT_EQ(r.blas_library, lib);
  EXPECT_EQ(r.openblas(), lib.find("openblas") != std::string::npos);
  EXPECT_NE(describe(r).find(lib), std::string::npos) << describe(r);
#ifdef OPENMOCAP_EXPECT_OPENBLAS
  EXPECT_TRUE(r.openblas()) << lib;
#endif
}

#ifdef __GLIBC__
TEST(CpuRuntime, KeepsLargeBlocksOnTheHeap) {
  // 48 MB is above glibc's largest dynamic mmap threshold (32 MB): without the
  // settings it is always a fresh mapping.
  const CpuRuntime r = configure_cpu_runtime({.heap_block_mb = 64});
  ASSERT_TRUE(r.heap_tuned);
  EXPECT_NE(describe(r).find("heap tuned"), std::string::npos);
  const std::size_t before = mallinfo2().hblks;
  char* volatile p = static_cast<char*>(std::malloc(48u << 20));
  ASSERT_NE(p, nullptr);
  std::memset(p, 1, 4096);
  const std::size_t during = mallinfo2().hblks;
  std::free(p);
  EXPECT_EQ(during, before);
}

TEST(CpuRuntime, LeavesTheHeapAloneWhenAsked) {
  const CpuRuntime r = configure_cpu_runtime({.tune_heap = false});
  EXPECT_FALSE(r.heap_tuned);
  EXPECT_NE(describe(r).find("heap default"), std::string::npos);
}
#endif

}  // namespace
}  // namespace omc::train
