#include "nlinkrl/util/atomic_file.hpp"

#include <fcntl.h>
#include <dirent.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {
namespace {

std::string reason() { return std::strerror(errno); }

// Writes all of `data` to `fd`; false with errno set on a short or failed write.
bool write_all(int fd, const std::string& data) {
  const char* p = data.data();
  size_t left = data.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  return true;
}

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// A device, pipe or socket given as the output (/dev/null, /dev/stdout, a FIFO) is written
// to, not replaced: there is nothing to make atomic and renaming over it would destroy it.
void write_through(const std::string& path, const std::string& content) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw UserError(fmt::format("cannot write '{}': {}", path, reason()));
  const bool ok = write_all(fd, content);
  const std::string why = ok ? std::string() : reason();
  if (::close(fd) != 0 && ok) throw UserError(fmt::format("error while writing '{}': {}", path, reason()));
  if (!ok) throw UserError(fmt::format("error while writing '{}': {}", path, why));
}

// The temporary file beside `target`: written, fsync'ed, renamed over it, then the directory
// fsync'ed, so after a crash (or power loss) the target is either the old or the new file.
void replace_atomically(const std::string& shown, const std::string& target, const std::string& content,
                        Durability durability) {
  const std::string tmp = temporary_path_for(target);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw UserError(fmt::format("cannot write '{}': {}", shown, reason()));
  auto fail = [&](const char* what) {
    const std::string why = reason();
    ::close(fd);
    ::unlink(tmp.c_str());
    throw UserError(fmt::format("{} '{}': {}", what, shown, why));
  };
  if (!write_all(fd, content)) fail("error while writing");
  if (durability == Durability::kSynced && ::fsync(fd) != 0) fail("error while writing");
  if (::close(fd) != 0) {
    const std::string why = reason();
    ::unlink(tmp.c_str());
    throw UserError(fmt::format("error while writing '{}': {}", shown, why));
  }
  rename_over(tmp, target);
  if (durability != Durability::kSynced) return;
  const int dir = ::open(directory_of(target).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);  // best effort: some file systems refuse fsync on directories
    ::close(dir);
  }
}

}  // namespace

std::string temporary_path_for(const std::string& path) {
  return fmt::format("{}.tmp.{}", path, static_cast<long>(::getpid()));
}

void rename_over(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0) {
    const std::string why = reason();
    std::remove(from.c_str());
    throw UserError(fmt::format("cannot rename '{}' to '{}': {}", from, to, why));
  }
}

int remove_stale_temporaries(const std::string& dir, const std::string& marker, bool anchored) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    const auto at = name.find(marker);
    if (at == std::string::npos || (anchored && at != 0)) continue;
    const auto digits = at + marker.size();
    const auto end = std::min(name.find_first_not_of("0123456789", digits), name.size());
    if (end == digits || end - digits > 9 || (end < name.size() && name[end] != '.')) continue;
    const long pid = std::strtol(name.c_str() + digits, nullptr, 10);
    // Only a process that is gone: ESRCH (EPERM is someone else's live process).
    if (pid <= 0 || pid == static_cast<long>(::getpid()) || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH)
      continue;
    const std::string path = dir + "/" + name;
    struct stat st {};
    if (::lstat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::unlink(path.c_str()) == 0) ++removed;
  }
  ::closedir(d);
  return removed;
}

void write_file_atomic(const std::string& path, const std::string& content, Durability durability) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (S_ISLNK(st.st_mode)) {
      // A symlinked output keeps its link: the file it points to is replaced.
      char resolved[PATH_MAX];
      if (::realpath(path.c_str(), resolved) == nullptr) {
        if (errno != ENOENT) throw UserError(fmt::format("cannot write '{}': {}", path, reason()));
        // A dangling link: create its target.
        char target[PATH_MAX];
        const ssize_t n = ::readlink(path.c_str(), target, sizeof target - 1);
        if (n < 0) throw UserError(fmt::format("cannot write '{}': {}", path, reason()));
        target[n] = '\0';
        std::string t(target);
        if (t.empty() || t[0] != '/') t = directory_of(path) + "/" + t;
        replace_atomically(path, t, content, durability);
        return;
      }
      struct stat target_st {};
      if (::stat(resolved, &target_st) == 0 && !S_ISREG(target_st.st_mode)) {
        if (S_ISDIR(target_st.st_mode)) throw UserError(fmt::format("cannot write '{}': it is a directory", path));
        write_through(resolved, content);
        return;
      }
      replace_atomically(path, resolved, content, durability);
      return;
    }
    if (S_ISDIR(st.st_mode)) throw UserError(fmt::format("cannot write '{}': it is a directory", path));
    if (!S_ISREG(st.st_mode)) {
      write_through(path, content);
      return;
    }
  }
  replace_atomically(path, path, content, durability);
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill) {
  std::ostringstream out(std::ios::binary);
  fill(out);
  write_file_atomic(path, out.str());
}

}  // namespace nlinkrl
