#include "nlinkrl/util/threads.hpp"

#include <dlfcn.h>

#include <cstdlib>

#include <fmt/format.h>
#include <torch/utils.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

void use_threads(int threads) {
  // More threads than this only contend (a node has at most a few hundred cores).
  if (threads < 1 || threads > 256) throw UserError(fmt::format("--threads must be in 1..256, got {}", threads));
  // OpenBLAS reads its variable when first used; set it before any matrix product.
  setenv("OPENBLAS_NUM_THREADS", std::to_string(threads).c_str(), 1);
  setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  // Already loaded by now, so also tell OpenBLAS directly (if it is the BLAS in use).
  using SetThreads = void (*)(int);
  if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(threads);
  torch::set_num_threads(threads);
  // Inter-op threads can be set once per process, before any parallel work.
  static bool interop_set = false;
  if (!interop_set) {
    interop_set = true;
    try {
      torch::set_num_interop_threads(1);
    } catch (const c10::Error&) {
    }
  }
}

}  // namespace nlinkrl
