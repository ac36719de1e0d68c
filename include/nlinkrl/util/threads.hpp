// One LibTorch (and OpenBLAS) thread per training: runs are deterministic and parallel
// cells of a sweep do not fight over the two cores.
#pragma once

namespace nlinkrl {

void use_threads(int threads = 1);
// The last use_threads() count (1 before any), for LibTorch's pools when its plugin loads.
int requested_threads();
// Exits (one line, code 2) when an address-space limit leaves OpenBLAS too little room for
// `threads` buffers (it would spin instead of failing); nothing without a limit.
void require_blas_address_space(int threads);

}  // namespace nlinkrl
