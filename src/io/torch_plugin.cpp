#include "nlinkrl/io/torch_plugin.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <deque>
#include <functional>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/build_info.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/threads.hpp"

namespace nlinkrl {
namespace {

constexpr const char* kPluginFile = "libnlinkrl_torch.so";

std::string dir_of(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

// Beside the binary that holds this code (the executable or the Python module), beside the
// executable, then in the build folder: the first that exists.
std::vector<std::string> candidates() {
  if (const char* env = std::getenv("NLINKRL_TORCH_PLUGIN"); env && *env) return {env};
  std::vector<std::string> out;
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&torch_plugin), &info) && info.dli_fname && *info.dli_fname) {
    if (char* real = ::realpath(info.dli_fname, nullptr)) {
      out.push_back(dir_of(real) + "/" + kPluginFile);
      std::free(real);
    }
  }
  if (char* exe = ::realpath("/proc/self/exe", nullptr)) {
    out.push_back(dir_of(exe) + "/" + kPluginFile);
    std::free(exe);
  }
  out.push_back(std::string(NLINKRL_BUILD_DIR) + "/" + kPluginFile);
  return out;
}

struct Loader {
  std::mutex mutex;  // held while loading
  std::mutex task_mutex;  // the preload thread and its queue
  std::thread preload;
  bool preloading = false;  // a preload thread is loading or running tasks
  std::deque<std::function<void()>> tasks;
  TorchPlugin* plugin = nullptr;  // under `mutex`
  std::atomic<bool> loaded{false};  // read without the lock, which load() holds for ~0.5 s
  std::string error;  // why it could not be loaded (then every call throws it)
  bool tried = false;
  int applied_threads = -1;  // LibTorch's pool size as last set

  void load() {  // under `mutex`
    if (tried) return;
    tried = true;
    const auto paths = candidates();
    std::string path = paths.front();
    for (const auto& p : paths)
      if (::access(p.c_str(), F_OK) == 0) {
        path = p;
        break;
      }
    if (::access(path.c_str(), F_OK) != 0) {
      error = fmt::format("the LibTorch plugin '{}' is missing (needed for TorchScript files and the torch backend)",
                          path);
      return;
    }
    // RTLD_LOCAL: the plugin's copies of nlinkrl's code stay its own.
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = ::dlerror();
      error = fmt::format("the LibTorch plugin '{}' cannot be loaded: {}", path, why ? why : "unknown error");
      return;
    }
    auto entry = reinterpret_cast<TorchPluginEntry>(::dlsym(handle, kTorchPluginSymbol));
    if (!entry) {
      error = fmt::format("the LibTorch plugin '{}' has no entry point '{}'", path, kTorchPluginSymbol);
      return;
    }
    // LibTorch and OpenBLAS are mapped now: is there still room for OpenBLAS's buffers?
    require_blas_address_space(requested_threads());
    plugin = entry(kTorchPluginInterface);
    loaded = plugin != nullptr;
    if (!plugin) {
      error = fmt::format("the LibTorch plugin '{}' is of another nlinkrl build (interface version)", path);
      return;
    }
  }

  ~Loader() {
    if (preload.joinable()) preload.join();  // never exit while dlopen runs in another thread
  }
};

Loader& loader() {
  static Loader l;
  return l;
}

}  // namespace

TorchPlugin& torch_plugin() {
  Loader& l = loader();
  // Held by a preload while it loads: waiting for the lock is waiting for the load.
  std::lock_guard<std::mutex> lock(l.mutex);
  l.load();
  // Exceptions from dlopen's constructors are not expected; an error string is one line.
  if (!l.plugin) throw UserError(l.error);
  // In the caller's thread (OpenMP's count is per thread), again whenever use_threads changed it.
  if (l.applied_threads != requested_threads()) {
    l.applied_threads = requested_threads();
    l.plugin->set_threads(l.applied_threads);
  }
  return *l.plugin;
}

void preload_torch_plugin() {
  Loader& l = loader();
  std::lock_guard<std::mutex> tasks(l.task_mutex);
  if (l.preloading || l.loaded || l.preload.joinable()) return;
  l.preloading = true;
  // dlopen holds the loader's lock for the whole load; this thread's kernels register their
  // thread-local scratch (which takes that lock) now, not in the middle of it.
  fixed::prepare_thread();
  // This thread also runs the tasks queued meanwhile: a thread started while dlopen runs would
  // wait for it (glibc's loader lock), and so would the training that starts it.
  l.preload = std::thread([&l] {
    {
      std::lock_guard<std::mutex> inner(l.mutex);
      l.load();
    }
    for (;;) {
      std::function<void()> task;
      {
        std::lock_guard<std::mutex> lock(l.task_mutex);
        if (l.tasks.empty()) {
          l.preloading = false;
          return;
        }
        task = std::move(l.tasks.front());
        l.tasks.pop_front();
      }
      task();
    }
  });
}

bool torch_plugin_loaded() { return loader().loaded; }

void after_torch_plugin_load(std::function<void()> task) {
  Loader& l = loader();
  {
    std::lock_guard<std::mutex> lock(l.task_mutex);
    if (l.preloading) {
      l.tasks.push_back(std::move(task));
      return;
    }
  }
  task();
}

void wait_for_torch_plugin_tasks() {
  Loader& l = loader();
  std::thread t;
  {
    std::lock_guard<std::mutex> lock(l.task_mutex);
    t = std::move(l.preload);
  }
  if (t.joinable()) t.join();
}

}  // namespace nlinkrl
