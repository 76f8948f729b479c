#include "openmocap/train/cpu_runtime.hpp"

#include <dlfcn.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <torch/torch.h>

#include <fmt/format.h>

#include <algorithm>

namespace omc::train {

std::string blas_library() {
  void* f = dlsym(RTLD_DEFAULT, "sgemm_");
  Dl_info info{};
  if (f == nullptr || dladdr(f, &info) == 0 || info.dli_fname == nullptr) return {};
  return info.dli_fname;
}

CpuRuntime configure_cpu_runtime(const CpuRuntimeOptions& o) {
  CpuRuntime r;
  r.blas_library = blas_library();
  if (o.threads > 0) {
    torch::set_num_threads(o.threads);
    // OpenBLAS keeps its own pool (all cores by default): without this a
    // "--threads 1" run would still use two cores inside every GEMM.
    using SetThreads = void (*)(int);
    if (auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(o.threads);
  }
  r.threads = torch::get_num_threads();
#ifdef __GLIBC__
  if (o.tune_heap && o.heap_block_mb > 0) {
    const int bytes = std::min(o.heap_block_mb, 256) * (1 << 20);  // mallopt takes an int
    // A fixed threshold (no dynamic adjustment), no trimming of the top of
    // the heap, and padding so that growing it is rare.
    r.heap_tuned = mallopt(M_MMAP_THRESHOLD, bytes) == 1 && mallopt(M_TRIM_THRESHOLD, 4 * bytes) == 1 &&
                   mallopt(M_TOP_PAD, bytes) == 1;
  }
#endif
  return r;
}

std::string describe(const CpuRuntime& r) {
  const std::string blas = r.blas_library.empty() ? std::string("none loaded")
                                                  : fmt::format("{} ({})", r.openblas() ? "OpenBLAS" : "not OpenBLAS",
                                                                r.blas_library);
  return fmt::format("BLAS {}, heap {}, {} thread{}", blas, r.heap_tuned ? "tuned" : "default", r.threads,
                     r.threads == 1 ? "" : "s");
}

}  // namespace omc::train
