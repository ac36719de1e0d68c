#include "nlinkrl/io/threads.hpp"

#include <cstdlib>

#include <torch/torch.h>

namespace nlinkrl {

void use_threads(int threads) {
  // OpenBLAS reads its variable when first used; set it before any matrix product.
  setenv("OPENBLAS_NUM_THREADS", std::to_string(threads).c_str(), 1);
  setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  torch::set_num_threads(threads);
  torch::set_num_interop_threads(1);
}

}  // namespace nlinkrl
