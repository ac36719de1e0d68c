// One LibTorch (and OpenBLAS) thread per training: runs are deterministic and parallel
// cells of a sweep do not fight over the two cores.
#pragma once

namespace nlinkrl {

void use_threads(int threads = 1);

}  // namespace nlinkrl
