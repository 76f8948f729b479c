#pragma once
// Process-wide settings that decide how fast libtorch trains the solver's
// small nets on a CPU (measured in docs/RESULTS.md, "Training speed"):
//
//  - the BLAS that libtorch's sgemm_ binds to. Debian's Ceres links ATLAS's
//    libf77blas, whose generic kernels shadow OpenBLAS for every library of
//    the process; the build therefore links OpenBLAS first
//    (OMC_OPENBLAS_LIBRARY in CMakeLists.txt), and blas_library() says which
//    one won.
//  - glibc's heap. The activations of one batch are a few MB each, above
//    glibc's default mmap threshold, so each was mmap'd, page-faulted,
//    zeroed and unmapped again on every step.
#include <string>

namespace omc::train {

struct CpuRuntimeOptions {
  /// torch intra-op threads and OpenBLAS threads (0: keep both defaults).
  int threads = 0;
  /// Serve blocks up to `heap_block_mb` from the heap and keep freed memory
  /// there (glibc only): a training process reuses the same sizes every step.
  bool tune_heap = true;
  int heap_block_mb = 256;  ///< at most 256
};

struct CpuRuntime {
  std::string blas_library;  ///< the file that sgemm_ resolves to ("" when none is loaded)
  bool heap_tuned = false;   ///< the glibc settings were accepted
  int threads = 0;           ///< torch's intra-op threads after the call

  bool openblas() const { return blas_library.find("openblas") != std::string::npos; }
};

/// Applies the options to this process; safe to call more than once.
CpuRuntime configure_cpu_runtime(const CpuRuntimeOptions& options = {});

/// The shared library that an unqualified sgemm_ (libtorch's) resolves to.
std::string blas_library();

/// One line for logs: "BLAS OpenBLAS (/lib/.../libopenblas.so.0), heap tuned, 1 thread".
std::string describe(const CpuRuntime& runtime);

}  // namespace omc::train
