// One LibTorch (and OpenBLAS) thread per training: runs are deterministic and parallel
// cells of a sweep do not fight over the two cores.
#pragma once

namespace nlinkrl {

void use_threads(int threads = 1);
// The last use_threads() count (1 before any), for LibTorch's pools when its plugin loads.
int requested_threads();

}  // namespace nlinkrl
