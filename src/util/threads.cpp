#include "nlinkrl/util/threads.hpp"

#include <dlfcn.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {
namespace {

std::atomic<int> requested{1};  // sweep workers call use_threads at once

// OpenBLAS takes a 128 MiB buffer per calling thread at its first matrix product and, when
// that allocation fails (an address-space limit, `ulimit -v`), retries forever at 100 % CPU
// instead of failing (and LibTorch's thread pool waits forever for a thread it could not
// start). Under such a limit the room for it (with a margin for what LibTorch
// maps meanwhile) is reserved and released before the first product - at the start and again
// once LibTorch's plugin is loaded (io/torch_plugin.cpp): short of it, one line instead of a
// spin. No limit, no check.
constexpr std::size_t kBlasRoomPerThread = std::size_t{192} << 20;

}  // namespace

void require_blas_address_space(int threads) {
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return;
  const std::size_t need = kBlasRoomPerThread * static_cast<std::size_t>(threads);
  void* room = ::mmap(nullptr, need, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (room == MAP_FAILED) {
    // Ends here, not by an exception: OpenBLAS's exit handler joins its worker thread, which
    // may itself be spinning on the same shortage since the library was loaded.
    const std::string line = fmt::format(
        "nlinkrl: error: the address-space limit (ulimit -v {} KiB) leaves less than the {} MiB the matrix library "
        "needs for its buffers; raise the limit by that much\n",
        static_cast<unsigned long long>(limit.rlim_cur / 1024), need >> 20);
    std::fflush(stdout);
    (void)!::write(2, line.data(), line.size());
    ::_exit(2);
  }
  ::munmap(room, need);
}

void use_threads(int threads) {
  // More threads than this only contend (a node has at most a few hundred cores).
  if (threads < 1 || threads > 256) throw UserError(fmt::format("--threads must be in 1..256, got {}", threads));
  // OpenBLAS comes with LibTorch's plugin, whose loader checks its room under an address-space
  // limit (require_blas_address_space); it reads its variable when loaded.
  setenv("OPENBLAS_NUM_THREADS", std::to_string(threads).c_str(), 1);
  setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  // If it is already loaded, also tell OpenBLAS directly.
  using SetThreads = void (*)(int);
  if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(threads);
  // LibTorch's pools are set when (and if) its plugin is loaded (io/torch_plugin.hpp).
  requested = threads;
}

int requested_threads() { return requested; }

}  // namespace nlinkrl
